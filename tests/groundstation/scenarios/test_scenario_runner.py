"""The live scenario runner, pure: what it refuses, how it starts, aborts and ends.

Motion capture is synthetic here (frames placed where each case needs the vehicles); the
flights themselves are in tests/system/test_live_coupling.py (real emulator over ptys).
"""

from __future__ import annotations

import numpy as np
import pytest

from groundstation.control.pd import PDGains
from groundstation.control.schedule import Scheduler
from groundstation.mocap.frame import MocapFrame
from groundstation.scenarios.catalogue import INTERCEPT, INTERCEPT_SCHEDULE, STATIC_COUPLING
from groundstation.scenarios.errors import ScenarioError
from groundstation.scenarios.pair import PairConfig
from groundstation.scenarios.runner import (
    ABORTED,
    COUPLED,
    DONE,
    ScenarioRun,
    plan_for,
    schedule_view,
)
from groundstation.scenarios.runner import INTERCEPT as RUN_INTERCEPT
from groundstation.station.config import HORC250
from groundstation.station.fleet import Fleet
from groundstation.station.types import StationMode
from groundstation.station.validation import Geofence
from groundstation.station.vehicle import VehicleStation

PAIR = PairConfig.parse("quad1:quad2")


def fleet(fence: Geofence | None = None) -> Fleet:
    cfgs = [PAIR.vehicle_config(HORC250.renamed(n)) for n in ("quad1", "quad2")]
    return Fleet(
        {c.name: VehicleStation(c.name, c.hl_params(), PAIR.station_config(c)) for c in cfgs},
        fence=fence,
    )


def see(gs: Fleet, t: float, **where: tuple[float, float, float]) -> None:
    """One tick with both vehicles seen at ``where`` (at rest)."""
    gs.tick(t, {n: MocapFrame(t, p, 0.0) for n, p in where.items()})


def flying(up=(-1.0, 0.0, 1.95), lo=(0.0, 0.0, 1.0), t=0.0) -> Fleet:
    gs = fleet()
    for i in range(10):
        see(gs, t + 0.05 * i, quad1=up, quad2=lo)
    gs.goto(t, "quad1", up)
    gs.goto(t, "quad2", lo)
    return gs


def test_static_coupling_refuses_a_lower_vehicle_that_does_not_fly() -> None:
    gs = flying()
    gs.stations["quad2"].idle()
    with pytest.raises(ScenarioError, match=r"lower vehicle quad2 must fly .* it is in idle"):
        ScenarioRun(STATIC_COUPLING, PAIR, gs, 1.0)


def test_static_coupling_refuses_an_upper_vehicle_below_the_lower() -> None:
    gs = flying(up=(-1.0, 0.0, 1.05), lo=(0.0, 0.0, 1.0))
    with pytest.raises(ScenarioError, match=r"quad1 must be above quad2 .*dz = 0\.05 m"):
        ScenarioRun(STATIC_COUPLING, PAIR, gs, 1.0)
    assert gs.stations["quad1"].mode is StationMode.GOTO  # nothing changed


def test_intercept_refuses_a_target_at_the_geofence() -> None:
    gs = flying(lo=(1.8, 0.0, 1.0))
    with pytest.raises(ScenarioError, match=r"to the geofence along \(0\.4, 0\.0, 0\.0\)"):
        ScenarioRun(INTERCEPT, PAIR, gs, 1.0)


def test_intercept_moves_the_target_then_launches_the_chaser_and_stops_inside_the_fence() -> None:
    gs = flying(lo=(0.0, 0.0, 1.0))
    gs.stations["quad1"].idle()  # armed on the ground is enough for intercept
    run = ScenarioRun(INTERCEPT, PAIR, gs, 1.0, Geofence())
    msgs = run.begin()
    assert any("quad2 moves at (0.4, 0.0, 0.0)" in m for m in msgs)
    lo = gs.stations["quad2"]
    assert lo.mode is StationMode.GOTO and np.allclose(lo.vel_sp, (0.4, 0.0, 0.0))
    assert gs.stations["quad1"].mode is StationMode.IDLE  # the chaser waits chaser_delay_s
    run.step(1.5)
    assert gs.stations["quad1"].mode is StationMode.IDLE
    msgs = run.step(2.0)
    assert run.state == RUN_INTERCEPT and gs.stations["quad1"].mode is StationMode.INTERCEPT
    # 2 m of travel to x = 3 − 1 (room to brake the caught stack), 5 s at 0.4 m/s
    run.step(1.0 + 2.0 / 0.4 - 0.1)
    assert np.allclose(lo.vel_sp, (0.4, 0.0, 0.0))
    msgs = run.step(1.0 + 2.0 / 0.4 + 0.01)
    assert any("stops at the end of its run" in m for m in msgs)
    assert np.allclose(lo.pos_sp, (2.0, 0.0, 1.0)) and np.allclose(lo.vel_sp, 0.0)
    # the stop is a target manoeuvre: the chaser's schedule goes back to its low gains
    sched = gs.stations["quad1"].scheduler
    assert sched is not None and sched.stage.name == "reacquire"


def test_operator_taking_the_chaser_out_aborts_and_both_hold() -> None:
    gs = flying()
    run = ScenarioRun(STATIC_COUPLING, PAIR, gs, 1.0)
    run.begin()
    assert gs.stations["quad1"].mode is StationMode.INTERCEPT
    gs.land("quad1")
    msgs = run.step(1.5)
    assert run.state == ABORTED and not run.active
    assert "quad1 left the interception (land)" in msgs[0]
    assert gs.stations["quad2"].mode is StationMode.HOLD
    assert "aborted" in run.status(1.6)


def test_no_coupling_within_the_timeout_aborts() -> None:
    gs = flying()
    run = ScenarioRun(STATIC_COUPLING, PAIR, gs, 1.0)
    run.begin()
    run.step(1.0 + STATIC_COUPLING.timeout_s - 0.1)
    assert run.active
    msgs = run.step(1.0 + STATIC_COUPLING.timeout_s + 0.1)
    assert run.state == ABORTED and "no coupling within 60 s" in msgs[0]
    assert (
        gs.stations["quad1"].mode is StationMode.HOLD
        and gs.stations["quad2"].mode is StationMode.HOLD
    )


def test_coupling_seen_in_motion_capture_then_the_stack_lands_after_3_s() -> None:
    gs = flying()
    run = ScenarioRun(STATIC_COUPLING, PAIR, gs, 1.0)
    run.begin()
    off = PAIR.data.linkage_offset_m
    t = 1.0
    while run.state != COUPLED and t < 5.0:  # the two held in the coupled geometry, at rest
        t += 0.05
        run.step(t)
        see(gs, t, quad1=(0.0, 0.0, 1.0 + off), quad2=(0.0, 0.0, 1.0))
    run.step(t + 0.05)
    assert run.state == COUPLED, run.status(t)
    assert (
        gs.stations["quad1"].mode is StationMode.COUPLED
        and gs.stations["quad2"].mode is StationMode.COUPLED
    )
    tc = gs.coupled_at["quad1"]
    assert run.step(tc + 2.9) == []  # nothing before the 3 s
    assert run.step(tc + 3.01) == ["scenario static-coupling: the stack lands"]
    assert gs.stations["quad1"]._joint_landing
    view = schedule_view(tc + 3.01, gs.stations["quad1"])
    assert view is not None and view.schedule == "joint"
    gs.stations["quad1"].idle()  # the stack landed
    assert run.step(tc + 9.0) == ["scenario static-coupling: done (quad1 idle)"]
    assert run.state == DONE


def test_schedule_view_and_live_retune_of_the_stage_in_force() -> None:
    s = Scheduler(INTERCEPT_SCHEDULE, 0.0)
    st = fleet().stations["quad1"]
    st.scheduler = s
    v = schedule_view(0.7, st)
    assert v is not None
    assert (v.stage, v.stage_index, v.in_stage_s, v.next_when) == (
        "launch",
        0,
        0.7,
        "1.5 s in stage",
    )
    msg = s.retune(PDGains(kp=(1.2, 1.2, 1.5), kd=(2.0, 2.0, 2.4)))
    assert "stage launch retuned" in msg
    assert s.gains.kp == (1.2, 1.2, 1.5) and s.stage.name == "launch"
    assert s.schedule.stages[1].gains == INTERCEPT_SCHEDULE.stages[1].gains  # others untouched
    assert INTERCEPT_SCHEDULE.stages[0].gains.kp == (1.0, 1.0, 1.5)  # the catalogue is data


def test_a_stack_caught_moving_at_the_fence_brakes_to_a_point_inside_it() -> None:
    """The brake set point (p + v kd/kp, up to 0.4 m on) of a stack caught at 0.4 m/s, 0.1 m
    from the fence, would lie outside it: it is moved 0.3 m inside, and the operator told."""
    fence = Geofence(x=(-2.0, 2.0))
    off = PAIR.data.linkage_offset_m
    for fenced, want_x in ((fence, 1.7), (None, None)):
        gs = fleet(fenced)
        x, t, v = 1.7, 0.0, 0.4
        for _ in range(10):  # both seen flying +x together, the upper on the lower
            see(gs, t, quad1=(x, 0.0, 1.0 + off), quad2=(x, 0.0, 1.0))
            t, x = t + 0.05, x + v * 0.05
        gs.goto(t, "quad2", (x, 0.0, 1.0), velocity=(v, 0.0, 0.0))
        gs.start_intercept(t, plan_for(INTERCEPT, PAIR))
        events: list[str] = []
        while "quad1" not in gs.coupled_at and t < 1.0:
            frames = {"quad1": (x, 0.0, 1.0 + off), "quad2": (x, 0.0, 1.0)}
            ticks = gs.tick(t, {n: MocapFrame(t, p, 0.0) for n, p in frames.items()})
            events += ticks["quad1"].events
            t, x = t + 0.05, x + v * 0.05
        up = gs.stations["quad1"]
        assert up.mode is StationMode.COUPLED, t
        notes = [m for m in events if "brake set point" in m]
        if want_x is None:  # free space: the brake point is ahead of the stack, past x = 2
            assert up.pos_sp[0] > 2.0 and notes == []
        else:
            assert up.pos_sp[0] == pytest.approx(want_x) and len(notes) == 1, notes
            assert up.pos_sp[2] == pytest.approx(1.0 + off, abs=0.05)
