"""Flight scripts: the format's parser (errors name the line) and the pure runner against
snapshots and answers."""

from __future__ import annotations

from dataclasses import replace

import pytest

from groundstation.bus import (
    LinkView,
    RequestResult,
    SetTarget,
    Snapshot,
    VehicleAction,
    VehicleView,
)
from groundstation.headless.errors import ScriptError
from groundstation.headless.runner import EmulatorAction, ScriptRunner
from groundstation.headless.script import load_script, parse_script
from tests.support.paths import FLIGHTS

LINK = LinkView("loop://", "connected", "v2", 10, 20, 0, 0, 0.03, 0.04, 400, 400, 1920)
VIEW = VehicleView(
    name="quad1", station_mode="idle", link=LINK, vehicle_mode="DISARMED", led_on=False,
    calibration_remaining_s=0.0, armed=False, failsafe="NONE", attitude_reported=(0, 0, 0),
    pulses_us=(1000.0,) * 4, telemetry_age_s=0.05, position=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0), yaw=0.0, position_sp=(0.0, 0.0, 0.0), yaw_sp=0.0,
    attitude_cmd=None, thrust_cmd_n=None, thrust_cmd_us=1100.0,
)  # fmt: skip


def snap(**kw: object) -> Snapshot:
    return Snapshot(t=0.0, vehicles=(replace(VIEW, **kw),), hl_rate_hz=20.0)


def test_the_example_scripts_parse() -> None:
    root = FLIGHTS
    names = sorted(root.glob("*.flight"))
    assert names
    for p in names:
        s = load_script(str(p))
        assert s.steps and s.vehicles() <= {"quad1", "quad2"}


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("arm", "line 1: arm VEHICLE"),
        ("\n\ngoto quad1 1 2", "line 3: goto VEHICLE X Y Z"),
        ("goto quad1 1 2 x", "goto needs 3 numbers"),
        ("wait flying quad1", "CONDITION one of"),
        ("wait link quad1", "needs 2 arguments"),
        ("arm quad1 expect=maybe", "expect=ok or expect=refused"),
        ("wait ready * timeout=soon", "timeout needs 1 numbers"),
        ("wait ready * colour=red", "unknown option colour="),
        ("fly quad1", "unknown step 'fly'"),
        ("emulator explode", "emulator kill | emulator restart"),
        ("# nothing", "no steps"),
        ("wait near quad1 0 0 0", "use 'wait reached'"),
    ],
)
def test_parse_errors_name_the_line_and_the_form(text: str, words: str) -> None:
    with pytest.raises(ScriptError, match=words):
        parse_script(text)


def test_runner_sends_requests_waits_for_answers_and_conditions() -> None:
    s = parse_script(
        """
        wait ready quad1 timeout=5
        arm quad1
        goto quad1 0 0 -1 expect=refused
        goto quad1 0 0 1 yaw=90
        wait reached quad1 tol=0.1 for=1
        emulator restart
        sleep 0.5
        check near quad1 0 0 1 tol=0.2
        """
    )
    r = ScriptRunner(s)
    assert r.update(0.0, None) == []  # no snapshot yet: waiting
    (arm,) = r.update(0.1, snap())
    assert arm == VehicleAction("quad1", "arm")
    assert r.update(0.2, snap()) == []  # waiting for the answer
    (bad,) = r.update(0.3, snap(), [RequestResult(arm, True, "armed")])
    assert isinstance(bad, SetTarget) and bad.position == (0.0, 0.0, -1.0)
    (good,) = r.update(0.4, snap(), [RequestResult(bad, False, "below the ground")])
    assert isinstance(good, SetTarget) and good.yaw == pytest.approx(1.5708, abs=1e-4)
    assert r.update(0.5, snap(), [RequestResult(good, True, "")]) == []
    there = snap(station_mode="goto", position=(0.0, 0.02, 0.97), position_sp=(0.0, 0.0, 1.0))
    assert r.update(1.0, there) == []
    assert r.update(1.5, snap(station_mode="goto", position=(0, 0, 0.5))) == []  # left: reset
    assert r.update(2.0, there) == []
    (emu,) = r.update(3.1, there)  # held for 1.1 s
    assert emu == EmulatorAction("restart")
    assert r.update(3.2, there) == []
    r.emulator_done(3.3, True, "restarted")
    r.update(3.4, there)
    r.update(3.95, there)
    assert r.done and not r.failed
    assert [x.ok for x in r.results] == [True] * 8


def test_runner_fails_on_timeouts_wrong_answers_and_checks() -> None:
    r = ScriptRunner(parse_script("wait armed quad1 timeout=1\narm quad1"))
    r.update(0.0, snap())
    r.update(1.5, snap())
    assert r.failed and "timed out after 1 s" in r.results[0].message
    assert "armed False" in r.results[0].message  # says what it saw
    assert len(r.skipped()) == 1
    r = ScriptRunner(parse_script("goto quad1 0 0 -1 expect=refused"))
    (req,) = r.update(0.0, snap())
    r.update(0.1, snap(), [RequestResult(req, True, "flying")])
    assert r.failed and "accepted, expected otherwise" in r.results[0].message
    r = ScriptRunner(parse_script("check motors-off quad1"))
    r.update(0.0, snap(armed=True, pulses_us=(1500.0,) * 4))
    assert r.failed
