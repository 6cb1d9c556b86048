"""Coupling in the world: magnet pull, contact, capture or bounce, the coupled plant, its
member views, momentum across capture, and the wake on the lower vehicle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.coupling.body import DEFAULT_ASSEMBLY
from firmware_emu.coupling.capture import CaptureFailure
from firmware_emu.coupling.mechanics import CouplingConfig
from firmware_emu.coupling.plant_wake import pair_wake_factors
from firmware_emu.coupling.wake import wake_thrust_factors
from firmware_emu.physics.imu import ImuParams
from firmware_emu.physics.rotations import euler_zyx, rot_z, rotation_zyx
from firmware_emu.physics.vehicles import HORC250, G
from firmware_emu.sim.world import World, WorldConfig

BARE = HORC250.with_drag((0.0, 0.0, 0.0))  # no drag: only gravity acts from outside
M_GROUP = BARE.mass_kg + DEFAULT_ASSEMBLY.mass_kg  # 0.57 kg each, assembly included
OFFSET = 0.15


def free_fall_pair(
    gap: float,
    closing: float,
    miss: tuple[float, float] = (0.0, 0.0),
    v1: tuple[float, float, float] = (0.3, -0.2, 0.0),
    lower_att: tuple[float, float, float] = (0.0, 0.0, 0.0),
    upper_att: tuple[float, float, float] = (0.0, 0.0, 0.0),
    lower_active: bool = True,
    wake: bool = False,
) -> World:
    """Two vehicles in free space, motors off (autopilots still calibrating), faces ``gap``
    apart along the upper's axis, the lower closing at ``closing`` [m/s]."""
    w = World(
        WorldConfig(ground_z=None, wake=wake),
        np.random.default_rng(0),
        coupling=CouplingConfig("upper", "lower", lower_active=lower_active),
    )
    for name in ("upper", "lower"):
        w.add_vehicle(name, BARE, imu_params=ImuParams.ideal())
    Ru = rotation_zyx(*upper_att)
    Rl = rotation_zyx(*lower_att)
    pu = np.array([1.0, 2.0, 10.0])
    face_u = pu + Ru @ [0, 0, -OFFSET / 2]
    face_l = face_u + Ru @ [miss[0], miss[1], -gap]
    pl = face_l - Rl @ [0, 0, OFFSET / 2]
    yu, yl = w.vehicles["upper"].plant.state, w.vehicles["lower"].plant.state
    yu[0:3], yu[3:6], yu[6:9] = pu, v1, upper_att
    yl[0:3], yl[3:6], yl[6:9] = pl, np.asarray(v1) + Ru @ [0, 0, closing], lower_att
    return w


def run_to_contact(w: World, max_steps: int = 400) -> None:
    for _ in range(max_steps):
        w.step()
        if w.captures:
            return
    raise AssertionError("no contact")


def momentum(w: World) -> np.ndarray:
    return np.sum([v.plant.params.mass_kg * v.plant.state[3:6] for v in w.vehicles.values()], 0)


def test_flight_params_carry_the_assembly() -> None:
    w = free_fall_pair(0.01, 0.0)
    assert w.vehicles["upper"].params.mass_kg == pytest.approx(M_GROUP)
    assert w.vehicles["upper"].bare_params is BARE


def test_momentum_is_conserved_across_capture_in_the_world() -> None:
    w = free_fall_pair(gap=0.02, closing=0.3, miss=(0.003, -0.002), lower_att=(0, 0, 0.5))
    p0, t0 = momentum(w), w.t
    run_to_contact(w)
    ev = w.captures[0]
    assert ev.result.success, ev.result.message
    pair = w.pair
    assert pair is not None and w.vehicles["upper"].coupled is pair
    # before contact: the magnets' pull is internal, only gravity changed the momentum
    before = M_GROUP * (ev.upper_state.velocity_m_s + ev.lower_state.velocity_m_s)
    m_t = pair.body.params.mass_kg
    assert m_t == pytest.approx(2 * M_GROUP)
    dt = ev.t - t0
    assert before == pytest.approx(p0 + np.array([0, 0, -m_t * G * dt]), abs=2e-3)
    # at capture: m1 V1 + m2 V2 = (m1 + m2) V3 (the 1 nm of pull-in left adds ~1e-7 m/s); the
    # group CGs' velocities v + R (ω × e) add nothing here: both spin alike (tests below)
    assert m_t * pair.state0[3:6] == pytest.approx(before, rel=1e-6)
    # the coupled state: the upper's attitude, CG where the two groups' CG was (it does not jump:
    # the lower seats its ~1 mm miss sideways, so the upper moves half that, not 0)
    R = rotation_zyx(*pair.state0[6:9])
    assert pytest.approx(ev.upper_state.attitude) == R
    su, sl = ev.upper_state, ev.lower_state
    z_u = su.attitude[:, 2]
    gap = -float(
        z_u @ (sl.position_m + sl.attitude[:, 2] * OFFSET / 2 - su.position_m + z_u * OFFSET / 2)
    )
    assert -1e-3 < gap <= 0.0  # penetration ≤ v dt, undone before the capture
    p_lower = sl.position_m + (gap - 1e-9) * z_u
    cg = 0.5 * (su.position_m + p_lower)  # equal groups, each CG 5.7 mm toward the other
    cg += 0.5 * DEFAULT_ASSEMBLY.mass_kg * 0.065 / M_GROUP * (sl.attitude[:, 2] - z_u)
    assert pair.state0[0:3] == pytest.approx(cg, abs=1e-9)
    held = ev.upper_state.position_m - R @ np.asarray(pair.body.upper.cg_offset_m)
    jump = float(np.linalg.norm(pair.state0[0:3] - held))
    assert jump == pytest.approx(0.5 * ev.result.miss_m, rel=0.05)  # not 0: the old rule
    assert jump > 4e-4
    assert ev.result.relative_yaw_rad == pytest.approx(0.5, abs=1e-3)


def test_members_see_the_shared_motion_in_their_own_axes() -> None:
    w = free_fall_pair(
        gap=0.01, closing=0.2, upper_att=(0.05, -0.03, 0.2), lower_att=(0.05, -0.03, 0.9)
    )
    run_to_contact(w)
    assert w.pair is not None
    for _ in range(3):
        w.step()
    y = w.pair.plant.state
    R = rotation_zyx(*y[6:9])
    b = w.pair.body
    lo, up = w.vehicles["lower"].state, w.vehicles["upper"].state
    assert euler_zyx(R @ rot_z(b.lower.yaw_rad)) == pytest.approx(tuple(lo[6:9]))
    assert tuple(up[6:9]) == pytest.approx(tuple(y[6:9]))
    assert lo[0:3] == pytest.approx(y[0:3] + R @ np.asarray(b.lower.cg_offset_m))
    assert lo[9:12] == pytest.approx(rot_z(b.lower.yaw_rad).T @ y[9:12])
    # rigidly 0.15 m apart, the lower below along the stack's axis
    assert float(np.linalg.norm(up[0:3] - lo[0:3])) == pytest.approx(OFFSET)
    # the IMUs read the member views (ideal IMU: roll equals the member's roll)
    assert w.vehicles["lower"].last_imu is not None
    assert w.vehicles["lower"].last_imu.roll == pytest.approx(lo[6], abs=0.02)


TILTED = (math.radians(15), 0.0, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "reason", "separates"),
    [
        ({"gap": 0.01, "closing": 0.2, "miss": (0.025, 0.0)}, CaptureFailure.LATERAL_MISS, True),
        ({"gap": 0.005, "closing": 1.6}, CaptureFailure.BOUNCE, True),
        # tilted faces touch at an edge: the full pull holds them there, unseated
        ({"gap": 0.01, "closing": 0.2, "lower_att": TILTED}, CaptureFailure.TILT, False),
    ],
)
def test_contact_outside_the_envelope_fails_and_bounces(
    kwargs: dict[str, object], reason: CaptureFailure, separates: bool
) -> None:
    w = free_fall_pair(**kwargs)  # type: ignore[arg-type]
    run_to_contact(w)
    ev = w.captures[0]
    assert not ev.result.success and ev.result.reason is reason
    assert w.pair is None and w.vehicles["lower"].coupled is None
    assert any(msg.startswith("capture failed") for _, msg in w.events)
    w.step()
    vu, vl = w.vehicles["upper"].plant.state[3:6], w.vehicles["lower"].plant.state[3:6]
    assert bool(vl[2] < vu[2]) == separates  # bounced: the faces now separate
    assert w.pair is None  # (a later contact is a new attempt: the magnets may pull it true)


def test_passive_lower_adds_no_rotors_and_its_pulses_are_ignored() -> None:
    w = free_fall_pair(gap=0.01, closing=0.2, lower_active=False)
    run_to_contact(w)
    assert w.pair is not None
    assert w.pair.body.params.n_rotors == 4 and w.pair.body.rotor_owner == ("upper",) * 4
    assert w.pair.pulses((1.0, 2.0, 3.0, 4.0), (9.0, 9.0, 9.0, 9.0)) == [1.0, 2.0, 3.0, 4.0]
    act = free_fall_pair(gap=0.01, closing=0.2)
    run_to_contact(act)
    assert act.pair is not None
    assert act.pair.pulses((1, 2, 3, 4), (5, 6, 7, 8)) == [1, 2, 3, 4, 5, 6, 7, 8]


def test_wake_takes_thrust_off_the_lower_rotors_only() -> None:
    w = free_fall_pair(gap=0.3, closing=0.0, wake=True)
    w_h = BARE.hover_omega_rad_s
    for v in w.vehicles.values():
        v.plant.state[12:] = w_h
    w.step()  # the wake is refreshed before the plants move
    eta_l = w.vehicles["lower"].plant.thrust_factor
    assert np.all(w.vehicles["upper"].plant.thrust_factor == 1.0)
    T = BARE.k_thrust * w_h**2
    hubs = [r.position_m for r in BARE.rotors]
    dz = OFFSET + 0.3
    direct = wake_thrust_factors(
        [(x, y, z + dz) for x, y, z in hubs], [T] * 4, hubs, [T] * 4, BARE.k_thrust
    )
    assert np.mean(eta_l) == pytest.approx(np.mean(direct), rel=1e-6)
    assert 0.3 < np.mean(eta_l) < 0.7


def test_wake_is_gone_when_clear_and_even_when_far_below() -> None:
    w = free_fall_pair(gap=0.3, closing=0.0)
    up, lo = w.vehicles["upper"].plant, w.vehicles["lower"].plant
    for p in (up, lo):
        p.state[12:] = BARE.hover_omega_rad_s
    lo.state[0] += 0.5  # laterally clear
    f = pair_wake_factors(up, lo)
    assert f is not None and f == pytest.approx((1.0,) * 4)
    lo.state[0] -= 0.5 - 0.06  # 6 cm off axis, 1.2 m below: jets merged, no torque
    lo.state[2] -= 0.8
    f = pair_wake_factors(up, lo)
    assert f is not None and max(f) - min(f) == pytest.approx(0.0, abs=1e-12) and f[0] < 0.95
    assert pair_wake_factors(lo, up) is None  # the upper is not under the lower
