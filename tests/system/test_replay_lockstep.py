"""Replay of a real lockstep log: the TUI's panels show what the MCAP holds at given times.

`firmware-emu sim hover` runs in a real subprocess and writes its MCAP; a ReplayClient opens
it in the TUI under Pilot, seeks to a few times, and the panel text is compared with the
log's own samples (the last one at or before the replay time, formatted as the panels do).
"""

from __future__ import annotations

import bisect
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from groundstation.mcaplog.reader import read_messages
from groundstation.replay.client import ReplayClient, Timeline
from groundstation.tui.app import QuadlinkApp
from groundstation.tui.widgets.fmt import deg, num
from tests.support.clock import FakeClock

# `firmware-emu sim` subprocess, its log in the replay TUI
pytestmark = [pytest.mark.e2e, pytest.mark.slow]

BIN = Path(sys.executable).parent
TIMES = (1.234, 3.456, 5.678)  # calibrating; armed and hovering; later in the hover [s]


@pytest.fixture(scope="module")
def hover_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("lockstep")
    out = tmp / "h.mcap"
    r = subprocess.run(
        [str(BIN / "firmware-emu"), "sim", "hover", "--seed", "2", "--duration", "6",
         "--calibration-s", "1", "--out", str(out), "--quiet"],
        cwd=tmp, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.exists(), r.stdout + r.stderr  # the hover's pass/fail is not this test's concern
    return out


def _at(msgs: dict[str, list[tuple[float, dict[str, Any]]]], topic: str, t: float) -> Any:
    """The last sample of `topic` at or before log time t."""
    series = msgs[topic]
    k = bisect.bisect_right([ts for ts, _ in series], t)
    assert k > 0, (topic, t)
    return series[k - 1][1]


def _expected(path: Path, t: float) -> list[str]:
    msgs: dict[str, list[tuple[float, dict[str, Any]]]] = {}
    for m in read_messages(path):
        msgs.setdefault(m.topic, []).append((m.log_time_ns / 1e9, m.data))
    st = _at(msgs, "/quad1/truth/state", t)
    p, yaw = st["position"], st["euler"]["yaw"]
    ap = _at(msgs, "/quad1/autopilot", t)
    ro, pi, ya = ap["attitude"]
    sp = _at(msgs, "/quad1/setpoint", t)
    pulses = _at(msgs, "/quad1/motors", t)["pulses_us"]
    lines = [
        "position " + f"{num(p['x'], 8)}{num(p['y'], 8)}{num(p['z'], 8)}{deg(yaw, 7)}",
        f" {ap['mode'].upper()} ",
        "motors µs" + "".join(f"{x:6.0f}" for x in pulses),
        "commanded" + f"{deg(sp['roll'], 7)}{deg(sp['pitch'], 8)}{deg(sp['yaw'], 7)}",
        f" {sp['thrust_us']:4.0f} µs",
        "reported " + f"{deg(ro, 7)}{deg(pi, 8)}{deg(ya, 7)}",
    ]
    if ap["calibration_remaining_s"] > 0:
        lines.append(f"calibrating {ap['calibration_remaining_s']:.1f} s")
    if "/quad1/hl_command" in msgs and t >= msgs["/quad1/hl_command"][0][0]:
        hl = _at(msgs, "/quad1/hl_command", t)
        q = hl["position_setpoint"]
        lines.append("set point" + f"{num(q['x'], 8)}{num(q['y'], 8)}{num(q['z'], 8)}")
        lines.append(f"  {hl['thrust_n']:5.2f} N")
        lines.append("station goto")
    else:
        lines.append("station idle")
    return lines


@pytest.mark.asyncio
async def test_replay_panels_show_the_lockstep_log_at_given_times(hover_log: Path) -> None:
    client = ReplayClient(Timeline.from_files([hover_log]), FakeClock(100.0))
    client.play(False)
    app = QuadlinkApp(client, title="replay")
    async with app.run_test(size=(140, 40)) as pilot:
        for t in TIMES:
            client.seek(t)
            for _ in range(40):
                if app.snapshot is not None and app.snapshot.t == pytest.approx(t):
                    break
                await pilot.pause(0.05)
            await pilot.pause(0.2)
            assert app.snapshot is not None and app.snapshot.t == pytest.approx(t)
            text = "\n".join(s.text for s in app.screen._compositor.render_strips())
            for want in _expected(hover_log, client.timeline.t0 + t):
                assert want in text, (t, want, text)
