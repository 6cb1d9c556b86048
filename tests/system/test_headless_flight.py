"""`groundstation --headless … --emulate` end to end: the real emulator subprocess over ptys,
the runtime in its own process, a flight script; judged on the script's checks, the ground
station's MCAP log and the emulator's ground-truth log."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from groundstation.cli.main import main
from groundstation.mcaplog.clock import read_clock
from groundstation.mcaplog.reader import LoggedMessage, read_messages, summary
from groundstation.protocol.messages import Command, CommandKind, Telemetry
from groundstation.protocol.parser import ground_decoder, vehicle_decoder
from groundstation.replay.client import Timeline
from groundstation.replay.tracks import truth_check

pytestmark = [pytest.mark.e2e, pytest.mark.slow]  # a headless flight on the real emulator over ptys

SCRIPT = """
wait ready * timeout=40
arm *
wait armed * timeout=3
goto quad1 0 0 -0.5 expect=refused        # below the ground
goto quad2 9 1.5 1 expect=refused         # outside the geofence
goto quad1 1.0 0.0 1.0
goto quad2 -1.0 1.5 1.0
wait reached * tol=0.15 for=1 timeout=25
goto quad1 0.0 -0.5 1.2
goto quad2 0.0 2.0 0.8
wait reached * tol=0.15 for=1 timeout=25
kill quad2                                # in flight: motors off at once
wait motors-off quad2 timeout=1
land quad1
wait landed quad1 timeout=20
wait disarmed * timeout=5
"""


def _messages(path: Path, topic: str) -> list[tuple[float, dict]]:
    return [(m.log_time_ns / 1e9, m.data) for m in read_messages(path, [topic])]


def _first_kill(messages: list[LoggedMessage], topic: str) -> float:
    """When the first raw-bytes record of ``topic`` carrying a KILL command was logged [s]."""
    return next(
        m.log_time_ns / 1e9
        for m in messages
        if m.topic == topic
        and any(isinstance(c, Command) and c.kind is CommandKind.KILL
                for c in vehicle_decoder().feed(bytes.fromhex(m.data["hex"])))
    )  # fmt: skip


@pytest.mark.timeout(150)
def test_two_vehicles_fly_point_to_point_refuse_bad_set_points_and_kill_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = tmp_path / "p2p.flight"
    script.write_text(SCRIPT)
    log = tmp_path / "gs.mcap"
    status = main(["--headless", str(script), "--emulate", "--vehicles", "2",
                   "--calibration-s", "1", "--log", str(log)])  # fmt: skip
    out = capsys.readouterr().out
    assert status == 0, out
    assert "PASSED (16/16 steps passed)" in out
    assert "z = -0.50 m is below the ground" in out and "outside the geofence" in out
    # -- the ground station's log: complete, every stream, decisions every tick ----------
    s = summary(log)
    assert s.complete
    for v in ("quad1", "quad2"):
        for stream in ("mocap/pose", "setpoint", "hl_command", "station", "serial/rx",
                       "serial/tx", "autopilot", "link"):  # fmt: skip
            assert s.channels[f"/{v}/{stream}"].count > 0, (v, stream)
    assert s.channels["/runtime/loop"].count > 5 and s.channels["/events"].count > 10
    # refused set points were answered, logged, and never became a station set point
    results = [d for _, d in _messages(log, "/operator") if d["phase"] == "result"]
    refused = [d for d in results if not d["ok"]]
    assert len(refused) == 2 and all(d["message"] for d in refused)
    for v in ("quad1", "quad2"):
        for _, d in _messages(log, f"/{v}/station"):
            sp = d["position_setpoint"]
            assert sp["z"] >= 0.0 and abs(sp["x"]) < 3.0
    # the set points were reached: station estimate at the end of each leg
    legs = {
        "quad1": [(1.0, 0.0, 1.0), (0.0, -0.5, 1.2)],
        "quad2": [(-1.0, 1.5, 1.0), (0.0, 2.0, 0.8)],
    }
    for v, targets in legs.items():
        rows = _messages(log, f"/{v}/station")
        for target in targets:
            near = [
                t for t, d in rows
                if d["mode"] == "goto"
                and tuple(d["position_setpoint"].values()) == pytest.approx(target)
                and math.dist(tuple(d["position_estimate"].values()), target) < 0.15
            ]  # fmt: skip
            assert near, (v, target)
    # -- kill: from the KILL frame written to the first telemetry showing motors off -----
    t_kill = None
    for t, d in _messages(log, "/quad2/serial/tx"):
        if any(isinstance(m, Command) and m.kind is CommandKind.KILL
               for m in vehicle_decoder().feed(bytes.fromhex(d["hex"]))):  # fmt: skip
            t_kill = t
            break
    assert t_kill is not None
    dec = ground_decoder()
    t_off = None
    for t, d in _messages(log, "/quad2/serial/rx"):
        for m in dec.feed(bytes.fromhex(d["hex"])):
            if isinstance(m, Telemetry) and t > t_kill and not m.armed and max(m.pulses_us) <= 1000:
                t_off = t
                break
        if t_off is not None:
            break
    assert t_off is not None and t_off - t_kill < 0.5  # vs 2 s for the link-loss failsafe
    # -- the emulator's ground truth: both on the ground at the end, motors off ----------
    emu_log = tmp_path / "gs-emu.mcap"
    assert summary(emu_log).complete  # quitting stopped the emulator cleanly
    for v in ("quad1", "quad2"):
        last = _messages(emu_log, f"/{v}/truth/state")[-1][1]
        assert last["position"]["z"] < 0.05, (v, last["position"])
        assert _messages(emu_log, f"/{v}/motors")[-1][1]["pulses_us"] == [1000.0] * 4
    # -- the two logs on one clock: each recorded its origin, replay merges them aligned ---
    origins = [read_clock(p) for p in (log, emu_log)]
    assert all(o is not None for o in origins)
    timeline = Timeline.from_files([emu_log, log])
    kill_tx = _first_kill(timeline.messages, "/quad2/serial/tx")
    # the same frame as the emulator read it from its port (its log: world time; the station's
    # /quad2/serial/rx holds downlink frames, which the vehicle decoder does not take)
    kill_rx = _first_kill(timeline.messages, "/quad2/serial/rx")
    # one instant on both clocks: a pty hop and one 200 Hz tick apart (measured 3.6 ms), give or
    # take the emulator running behind its schedule; unaligned the logs were 0.17-0.5 s apart
    assert abs(kill_rx - kill_tx) < 0.05, kill_rx - kill_tx
    for v in ("quad1", "quad2"):
        whole = timeline.t_end - timeline.t0
        check = truth_check(timeline.tracks[v], timeline.t_end, window_s=whole)
        assert check.clock_offset_s == 0.0  # given by the logs, not estimated
        assert check.lag_s is not None and 0.0 <= check.lag_s < 0.03, check
