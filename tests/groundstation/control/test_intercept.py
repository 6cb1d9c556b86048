"""Interception law (3.25), docking, joint controller, trim, downwash map, coupling detection,
and the ground station's INTERCEPT and COUPLED modes, without the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.coupling.wake import wake_thrust_factors
from firmware_emu.physics.vehicles import HORC250, G
from firmware_emu.sim.coupling import downwash_map
from groundstation.control.downwash import DownwashMap
from groundstation.control.highlevel import HLParams
from groundstation.control.intercept import Docking, InterceptParams, Phase, intercept_acceleration
from groundstation.control.inversion import invert_small_angle
from groundstation.control.joint import CouplingDetector, JointParams, brake_setpoint, joint_outputs
from groundstation.control.pd import PDGains
from groundstation.control.schedule import GainSchedule
from groundstation.control.thrust_map import ThrustMap
from groundstation.control.trim import Trim, TrimParams
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol.messages import CommandKind
from groundstation.station.fleet import CouplingPlan, Fleet
from groundstation.station.types import StationMode
from groundstation.station.vehicle import VehicleStation

GAINS = PDGains(kp=(2.0, 3.0, 4.0), kd=(1.5, 2.5, 3.0))


def test_interception_law_is_pd_on_relative_state_to_the_point_above_the_target() -> None:
    chaser_p, chaser_v = np.array([0.5, -0.2, 1.2]), np.array([0.1, 0.0, -0.1])
    target_p, target_v = np.array([1.0, 0.3, 1.0]), np.array([0.4, 0.0, 0.0])
    offset = np.array([0.0, 0.0, 0.15])
    a = intercept_acceleration(GAINS, chaser_p, chaser_v, target_p, target_v, offset)
    dpos = target_p + offset - chaser_p
    dvel = target_v - chaser_v
    assert a == pytest.approx(np.asarray(GAINS.kp) * dpos + np.asarray(GAINS.kd) * dvel)
    # on the aim point and matching velocity: no command
    zero = intercept_acceleration(GAINS, target_p + offset, target_v, target_p, target_v, offset)
    assert zero == pytest.approx(np.zeros(3))


def test_docking_holds_the_approach_height_then_descends_to_below_contact() -> None:
    p = InterceptParams()
    d = Docking(p, 0.0)
    off, rate, ev = d.aim(0.05, error_m=0.5, lateral_m=0.4)
    assert off == pytest.approx([0.0, 0.0, p.linkage_offset_m + p.approach_height_m])
    assert rate == 0.0 and ev == [] and d.phase is Phase.APPROACH
    t = 0.05
    events: list[str] = []
    while d.phase is Phase.APPROACH:  # aligned: 10 mm lateral, 20 mm vertical
        t += 0.05
        _, _, ev = d.aim(t, error_m=math.hypot(0.01, 0.02), lateral_m=0.01)
        events += ev
    assert t == pytest.approx(0.05 + 0.05 + p.align_hold_s, abs=0.051)
    assert events == ["docking: aligned within 20 mm, descending"]
    rates = []
    while t < 20.0:
        t += 0.05
        off, rate, ev = d.aim(t, error_m=0.005, lateral_m=0.005)
        rates.append(rate)
    fast = min(p.descent_speed_max_m_s, p.approach_height_m / p.descent_time_s)
    assert -max(rates, key=abs) == pytest.approx(fast, rel=0.05)  # fast high up
    nonzero = [r for r in rates if r != 0.0]
    assert nonzero[-1] == pytest.approx(-p.descent_speed_m_s)  # slow near contact
    assert off[2] == pytest.approx(p.linkage_offset_m - p.press_m) and rates[-1] == 0.0


def test_docking_climbs_back_when_the_lateral_error_grows() -> None:
    p = InterceptParams()
    d = Docking(p, 0.0)
    d.phase = Phase.DESCEND
    _, rate, ev = d.aim(0.05, error_m=0.06, lateral_m=0.06)
    assert d.phase is Phase.APPROACH and ev and "climbing back" in ev[0]
    assert rate == pytest.approx(0.0)  # already at the approach height
    d.phase, d.h = Phase.DESCEND, 0.05  # close to contact the abort is off
    d.aim(0.1, error_m=0.06, lateral_m=0.06)
    assert d.phase is Phase.DESCEND


def test_docking_reference_matches_the_target_yaw_and_velocity() -> None:
    p = InterceptParams(yaw_offset_rad=0.1)
    d = Docking(p, 0.0)
    pos, vel, yaw, _ = d.reference(0.05, (0, 0, 0), (1.0, 2.0, 1.0), (0.4, 0.0, 0.0), 0.5)
    assert pos == pytest.approx([1.0, 2.0, 1.0 + p.linkage_offset_m + p.approach_height_m])
    assert vel == pytest.approx([0.4, 0.0, 0.0]) and yaw == pytest.approx(0.6)


def joint(active: bool = True) -> JointParams:
    m = 1.14
    return JointParams(m, ThrustMap.tuned_for_hover(m, 1722.0), active, 0.15)


def test_joint_sends_both_autopilots_the_same_collective_and_their_own_axes() -> None:
    jp = joint()
    yaw_u, yaw_l = 0.3, 0.3 + math.radians(40)
    out = joint_outputs(jp, GAINS, (0, 0, 1), (0, 0, 0), yaw_u, yaw_l, (1, 0.5, 1.2), 0.0, 0.35)
    assert out.lower is not None
    assert out.upper.thrust_us == out.lower.thrust_us  # one collective for 8 rotors
    a = np.asarray(out.upper.a_des)
    assert out.upper.thrust_n == pytest.approx(jp.mass_kg * (G + a[2]))
    for o, yaw in ((out.upper, yaw_u), (out.lower, yaw_l)):
        inv = invert_small_angle(a, yaw, jp.mass_kg)
        assert (o.roll, o.pitch) == pytest.approx((inv.roll, inv.pitch))
    # the lower chases the same yaw error in its own axes
    assert out.lower.yaw_sp - yaw_l == pytest.approx(0.35 - yaw_u)
    hover = joint_outputs(jp, GAINS, (0, 0, 1), (0, 0, 0), 0.0, 0.0, (0, 0, 1))
    assert hover.upper.thrust_us == pytest.approx(1722.0)  # the coupled hover pulse
    passive = joint_outputs(joint(False), GAINS, (0, 0, 1), (0, 0, 0), 0.0, 0.0, (0, 0, 1))
    assert passive.lower is None


def test_brake_setpoint_asks_for_zero_acceleration_horizontally() -> None:
    sp = brake_setpoint((1, 2, 3), (0.4, -0.2, -0.3), GAINS, 10.0)
    assert sp == pytest.approx([1 + 0.4 * 1.5 / 2, 2 - 0.2 * 2.5 / 3, 3])
    capped = brake_setpoint((0, 0, 0), (4.0, 0, 0), GAINS, 0.4)
    assert capped == pytest.approx([0.4, 0, 0])


def test_coupling_detector_needs_the_coupled_geometry_held_and_co_motion() -> None:
    det = CouplingDetector(0.15)
    tilt = math.radians(8)
    coupled = (0.15 * math.sin(tilt), 0.0, 0.15 * math.cos(tilt))
    assert not det.update(coupled, (0, 0, 0.02))
    assert det.update(coupled, (0, 0, 0.02))  # 2 ticks
    for rel, vel in [
        ((0.0, 0.0, 0.17), (0, 0, 0)),  # 20 mm apart: not touching
        ((0.06, 0.0, 0.138), (0, 0, 0)),  # pressed down beside the target
        (coupled, (0, 0, -0.3)),  # closing, not moving as one
        ((0.0, 0.0, -0.15), (0, 0, 0)),  # upside down
    ]:
        d = CouplingDetector(0.15)
        assert not (d.update(rel, vel) or d.update(rel, vel)), rel


def test_trim_integrates_inside_its_zone_clamps_and_holds_when_saturated() -> None:
    tr = Trim(TrimParams(ki=(1.0, 1.0, 2.0), limit_m_s2=(0.5, 0.5, 0.5), zone_m=0.1))
    tr.update(0.0, (0.05, 0.2, 0.05))
    acc = tr.update(0.5, (0.05, 0.2, 0.05))
    assert acc == pytest.approx([0.025, 0.0, 0.05])  # y outside the zone
    assert tr.update(1.0, (0.05, 0, 0.05), saturated=True) == pytest.approx(acc)
    for k in range(3, 80):
        acc = tr.update(0.5 * k, (0.05, 0.05, 0.05))
    assert acc == pytest.approx([0.5, 0.5, 0.5])  # clamped
    tr.reset()
    tr.update(0.0, (0, 0, 0))
    assert tr.update(0.5, (0.01, 0, 0), ki=(10.0, 0, 0))[0] == pytest.approx(0.05)


def test_downwash_map_matches_the_wake_model_and_is_one_outside() -> None:
    flight = HORC250  # the table is built from the emulator's wake model
    dm = downwash_map(flight)
    assert dm.at(-0.1, 0.0) == 1.0 and dm.at(0.5, 2.0) == 1.0 and dm.at(9.0, 0.0) == 1.0
    # coaxial at 0.15 m: the lower hovering in the wake, self-consistent with its faster rotors
    eta = dm.at(0.15, 0.0)
    T = flight.mass_kg * G / 4
    hubs = [r.position_m for r in flight.rotors]
    up = [(x, y, z + 0.15) for x, y, z in hubs]
    f = np.mean(wake_thrust_factors(up, [T] * 4, hubs, [T / eta] * 4, flight.k_thrust))
    assert eta == pytest.approx(f, rel=0.01)
    assert 0.4 < eta < 0.7  # half the disk in a 13 m/s slipstream
    tbl = DownwashMap((0.1, 0.2), (0.0, 0.1), ((0.5, 0.9), (0.6, 1.0)))
    assert tbl.at(0.15, 0.05) == pytest.approx(0.75)


def hl(mass: float = 0.57) -> HLParams:
    return HLParams(PDGains.uniform(2.0, 1.7), mass, ThrustMap.tuned_for_hover(mass, 1613.0))


def frames(t: float, up: tuple[float, float, float], lo: tuple[float, float, float]) -> dict:
    return {"chaser": MocapFrame(t, up, 0.2), "target": MocapFrame(t, lo, 0.2)}


@pytest.mark.parametrize("active", [True, False])
def test_ground_station_intercepts_detects_coupling_and_flies_the_stack(active: bool) -> None:
    gs = Fleet({"chaser": VehicleStation("chaser", hl()), "target": VehicleStation("target", hl())})
    gs.goto(0.0, "target", (1.0, 0.0, 1.0))
    plan = CouplingPlan(
        "chaser", "target", InterceptParams(), GainSchedule.fixed("i", GAINS), joint(active),
        GainSchedule.fixed("j", GAINS),
    )  # fmt: skip
    gs.start_intercept(0.0, plan)
    ticks = gs.tick(0.0, frames(0.0, (0.0, 0.0, 1.5), (1.0, 0.0, 1.0)))
    ref = gs.stations["chaser"].reference_pos
    assert ref == pytest.approx([1.0, 0.0, 1.0 + 0.15 + InterceptParams().approach_height_m])
    assert ticks["chaser"].mode is StationMode.INTERCEPT
    # the two bodies now rest as one, 0.15 m apart (the velocity estimates settle first)
    t, commands, events = 0.0, [], []
    for _ in range(40):
        t += 0.05
        ticks = gs.tick(t, frames(t, (1.0, 0.0, 1.15), (1.0, 0.0, 1.0)))
        commands += list(ticks["target"].commands)
        events += [e for tk in ticks.values() for e in tk.events]
    assert gs.is_coupled("chaser") and gs.is_coupled("target")
    assert any("coupling detected from motion capture" in e for e in events)
    up, lo = ticks["chaser"], ticks["target"]
    assert up.hl is not None and up.hl.thrust_us == pytest.approx(1722.0, abs=5.0)
    if active:
        assert lo.hl is not None and lo.setpoint.thrust_us == up.setpoint.thrust_us
        assert commands == []
    else:  # motors off: dead weight, the upper alone is commanded
        assert lo.hl is None and [c.kind for c in commands] == [CommandKind.KILL]
    # set points are the upper's; the lower's reference follows the linkage below it
    gs.goto(t, "chaser", (2.0, 0.0, 1.5))
    gs.tick(t + 0.05, frames(t + 0.05, (1.0, 0.0, 1.15), (1.0, 0.0, 1.0)))
    assert gs.stations["target"].reference_pos == pytest.approx([2.0, 0.0, 1.35])
    gs.goto(t, "target", (5.0, 5.0, 1.0))  # the lower has no set points of its own now
    ticks = gs.tick(t + 0.1, frames(t + 0.1, (1.0, 0.0, 1.15), (1.0, 0.0, 1.0)))
    assert any("set point ignored" in e for e in ticks["target"].events)
    assert gs.stations["target"].reference_pos == pytest.approx([2.0, 0.0, 1.35])
