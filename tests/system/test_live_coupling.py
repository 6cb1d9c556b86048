"""Coupling in real time: `groundstation --headless flights/….flight --emulate --pair quad1:quad2`.

The real emulator subprocess (`firmware-emu serve --couple quad1:quad2`: magnets, capture
envelope, wake) over ptys, the runtime in its own process, the shipped flight scripts. Judged
on the script's result, the ground station's log (modes, gain stages, what it decided) and the
emulator's ground truth (the capture event, the stack's geometry, the landing).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from groundstation.cli.main import main
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.replay.client import Timeline
from groundstation.scenarios.catalogue import DOCK
from tests.support.paths import FLIGHTS

pytestmark = [pytest.mark.e2e, pytest.mark.slow]  # two coupling flights in real time (~65 s)

OFFSET_M = 0.15  # the pair file's linkage offset


def _rows(path: Path, topic: str) -> list[tuple[float, dict]]:
    return [(m.log_time_ns / 1e9, m.data) for m in read_messages(path, [topic])]


def _fly(tmp_path: Path, script: str, capsys: pytest.CaptureFixture[str]) -> tuple[Path, Path, str]:
    log = tmp_path / "gs.mcap"
    status = main(["--headless", str(FLIGHTS / script), "--emulate", "--pair", "quad1:quad2",
                   "--log", str(log)])  # fmt: skip
    out = capsys.readouterr().out
    assert status == 0, out
    return log, log.with_name("gs-emu.mcap"), out


def _capture(emu_log: Path) -> tuple[float, float, float]:
    """(time, miss [mm], closing speed [m/s]) of the one capture the emulator logged."""
    caps = [(t, d["message"]) for t, d in _rows(emu_log, "/events") if "capture:" in d["message"]]
    assert len(caps) == 1, caps
    t, text = caps[0]
    assert "quad1 coupled to quad2 (active" in text, text
    m = re.search(r"miss ([\d.]+) mm, closing ([\d.]+) m/s", text)
    assert m, text
    return t, float(m.group(1)), float(m.group(2))


def _truth(emu_log: Path, v: str) -> list[tuple[float, tuple[float, float, float]]]:
    return [
        (t, (d["position"]["x"], d["position"]["y"], d["position"]["z"]))
        for t, d in _rows(emu_log, f"/{v}/truth/state")
    ]


def _check_stack(emu_log: Path, t_cap: float, until: float) -> None:
    """Between capture and ``until`` the two move as one body, the upper OFFSET above."""
    up = dict(_truth(emu_log, "quad1"))
    lo = _truth(emu_log, "quad2")
    n = 0
    for t, p in lo:
        if t_cap + 0.1 < t < until and t in up:
            q = up[t]
            assert q[2] - p[2] == pytest.approx(OFFSET_M, abs=0.01), t
            assert math.hypot(q[0] - p[0], q[1] - p[1]) < 0.03, t  # rigid: tilt × offset
            n += 1
    assert n > 100


def _stages(gs_log: Path, v: str) -> list[str]:
    out: list[str] = []
    for _, d in _rows(gs_log, f"/{v}/station"):
        s = d.get("gain_stage")
        if s and (not out or out[-1] != s):
            out.append(s)
    return out


@pytest.mark.timeout(240)
def test_static_coupling_couples_in_real_time_and_the_stack_lands(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    gs_log, emu_log, out = _fly(tmp_path, "static_coupling.flight", capsys)
    assert "PASSED (11/11 steps passed)" in out
    assert summary(gs_log).complete and summary(emu_log).complete
    t_cap, miss_mm, closing = _capture(emu_log)
    assert miss_mm < 15.0 and closing < 1.27  # inside the capture envelope (THESIS-NOTES §7)
    # the station went through the whole interception schedule, then the joint one
    assert _stages(gs_log, "quad1") == [
        "intercept/launch", "intercept/reacquire", "intercept/pursuit", "intercept/dock",
        "joint/moderate", "joint/aggressive",
    ]  # fmt: skip
    # replayed, the log shows the stage in force and its gains at any time
    dock_t = next(
        t for t, d in _rows(gs_log, "/quad1/station") if d["gain_stage"] == "intercept/dock"
    )
    tl = Timeline.from_files([gs_log])
    view = next(v for v in tl.snapshot(dock_t + 0.5).vehicles if v.name == "quad1")
    assert view.schedule is not None and view.schedule.stage == "dock"
    assert view.schedule.kp == DOCK.kp and view.schedule.stage_index == 3
    assert view.schedule.in_stage_s == pytest.approx(0.5, abs=0.06)
    modes = [d["mode"] for _, d in _rows(gs_log, "/quad2/station")]
    assert "coupled" in modes and modes[-1] == "idle"
    events = [d["message"] for _, d in _rows(gs_log, "/events")]
    detected = [e for e in events if "coupling detected from motion capture" in e]
    assert len(detected) == 1
    landed = [t for t, d in _rows(gs_log, "/events") if "stack landed" in d["message"]]
    assert len(landed) == 1
    # the stack, as the emulator's truth has it: one body until it is on the ground
    truth_lo = _truth(emu_log, "quad2")
    _check_stack(emu_log, t_cap, truth_lo[-1][0] - 0.5)
    assert truth_lo[-1][1][2] < 0.02  # the lower ends on the ground ...
    up_end = _truth(emu_log, "quad1")[-1][1]
    assert up_end[2] == pytest.approx(OFFSET_M, abs=0.02)  # ... the upper on top of it


@pytest.mark.timeout(240)
def test_intercept_catches_the_moving_target_in_real_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    gs_log, emu_log, out = _fly(tmp_path, "intercept.flight", capsys)
    assert "PASSED (14/14 steps passed)" in out
    t_cap, miss_mm, closing = _capture(emu_log)
    assert miss_mm < 15.0 and closing < 1.27
    # the target's set point moved at 0.4 m/s when the scenario started
    sp = [(t, d["position_setpoint"]) for t, d in _rows(gs_log, "/quad2/station")]
    moving = [d for _, d in sp if d["x"] > -2.4]
    assert moving, "the target never moved"
    # after the capture the stack climbed 0.5 m, then landed
    events = [d["message"] for _, d in _rows(gs_log, "/events")]
    assert any("the stack flies to" in e for e in events)
    lo = _truth(emu_log, "quad2")
    z_cap = next(p[2] for t, p in lo if t >= t_cap)
    assert max(p[2] for t, p in lo if t > t_cap) > z_cap + 0.4
    assert lo[-1][1][2] < 0.02
