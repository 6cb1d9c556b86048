"""Capture in the world: the coupled plant starts with the total linear and angular momentum of
the two vehicles (spins and orbital terms about the combined CG), not the upper's rates; the
coupled inertia the plant integrates is refused if it has products of inertia."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from firmware_emu.coupling.body import DEFAULT_ASSEMBLY, assembly_arm_m, with_assembly
from firmware_emu.coupling.capture import RigidState, attempt_capture
from firmware_emu.coupling.errors import CouplingError
from firmware_emu.coupling.impact import BodyMotion
from firmware_emu.coupling.mechanics import (
    CaptureEvent,
    CoupledPair,
    CouplingConfig,
    check_coupling_inertia,
    couple,
)
from firmware_emu.physics.imu import ImuParams
from firmware_emu.physics.rotations import rotation_zyx
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.sim.world import World, WorldConfig

BARE = HORC250.with_drag((0.0, 0.0, 0.0))  # no drag: only gravity acts from outside
FLY = with_assembly(BARE)
OFFSET = 0.15
E_GROUP = DEFAULT_ASSEMBLY.mass_kg * assembly_arm_m(OFFSET) / FLY.mass_kg  # 5.7 mm


def pair_world(
    gap: float,
    closing: float,
    miss: tuple[float, float],
    v1: tuple[float, float, float],
    v_lat: tuple[float, float],
    w_upper: tuple[float, float, float],
    w_lower: tuple[float, float, float],
    lower_yaw: float,
) -> World:
    """Two vehicles in free space, motors off, faces ``gap`` apart on the upper's axis (plus
    ``miss``), the lower closing at ``closing`` and moving ``v_lat`` sideways relative to the
    upper, each spinning at its body rates."""
    w = World(
        WorldConfig(ground_z=None),
        np.random.default_rng(0),
        coupling=CouplingConfig("upper", "lower"),
    )
    for name in ("upper", "lower"):
        w.add_vehicle(name, BARE, imu_params=ImuParams.ideal())
    pu = np.array([1.0, 2.0, 10.0])
    face_l = pu + np.array([miss[0], miss[1], -OFFSET / 2 - gap])
    pl = face_l - np.array([0, 0, OFFSET / 2])
    yu, yl = w.vehicles["upper"].plant.state, w.vehicles["lower"].plant.state
    yu[0:3], yu[3:6], yu[9:12] = pu, v1, w_upper
    yl[0:3], yl[9:12] = pl, w_lower
    yl[3:6] = np.asarray(v1) + np.array([v_lat[0], v_lat[1], closing])
    yl[8] = lower_yaw
    return w


def run_to_capture(w: World, max_steps: int = 400) -> tuple[CaptureEvent, CoupledPair]:
    for _ in range(max_steps):
        w.step()
        if w.captures:
            ev = w.captures[0]
            assert ev.result.success, ev.result.message
            assert w.pair is not None
            return ev, w.pair
    raise AssertionError("no contact")


def groups(ev: CaptureEvent) -> list[BodyMotion]:
    """The two vehicle + assembly groups at contact, by hand: each CG 5.7 mm toward the other
    vehicle, with_assembly's inertia; the lower moved back by the penetration (the world's
    projection to touching faces) with the last 1 nm of pull-in's v_d."""
    su, sl = ev.upper_state, ev.lower_state
    z_u = su.attitude[:, 2]
    f_u = su.position_m - z_u * OFFSET / 2
    f_l = sl.position_m + sl.attitude[:, 2] * OFFSET / 2
    gap = -float(z_u @ (f_l - f_u))
    assert ev.result.disturbance is not None
    v_d = np.asarray(ev.result.disturbance.v_d_inertial_m_s)
    out = []
    for s, sign, dp, dv in ((su, -1.0, 0.0, 0.0), (sl, 1.0, (gap - 1e-9) * z_u, v_d)):
        e = np.array([0.0, 0.0, sign * E_GROUP])
        p = s.position_m + dp + s.attitude @ e
        v = s.velocity_m_s + dv + s.attitude @ np.cross(s.rates_rad_s, e)
        out.append(BodyMotion.of(FLY.mass_kg, FLY.inertia_kg_m2, p, v, s.attitude, s.rates_rad_s))
    return out


def coupled_motion(pair: CoupledPair) -> BodyMotion:
    y = pair.state0
    R = rotation_zyx(*(float(a) for a in y[6:9]))
    inertia = np.asarray(pair.body.inertia_full_kg_m2)
    return BodyMotion.of(pair.body.params.mass_kg, inertia, y[0:3], y[3:6], R, y[9:12])


def plant_momenta(w: World, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P and L of the free plants as they integrate them (CG at the state's position)."""
    P, L = np.zeros(3), np.zeros(3)
    for v in w.vehicles.values():
        y, m = v.plant.state, v.plant.params.mass_kg
        R = rotation_zyx(*(float(a) for a in y[6:9]))
        P += m * y[3:6]
        L += R @ (np.diag(v.plant.params.inertia_kg_m2) @ y[9:12])
        L += m * np.cross(y[0:3] - point, y[3:6])
    return P, L


CASES = {
    # centring shear of a 3.6 mm miss spins both vehicles the same way while their CGs move
    # apart sideways: the orbital term cancels most of the spin
    "magnet-shear": dict(
        gap=0.02,
        closing=0.3,
        miss=(0.003, -0.002),
        v1=(0.3, -0.2, 0.0),
        v_lat=(0.0, 0.0),
        w_upper=(0.0, 0.0, 0.0),
        w_lower=(0.0, 0.0, 0.0),
        lower_yaw=0.5,
    ),
    # both spinning differently, the lower sliding sideways under the upper
    "spinning-sliding": dict(
        gap=0.01,
        closing=0.4,
        miss=(-0.004, 0.002),
        v1=(0.5, 0.1, -0.2),
        v_lat=(0.08, -0.05),
        w_upper=(0.3, -0.2, 0.6),
        w_lower=(-0.25, 0.15, -0.8),
        lower_yaw=-1.2,
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_world_capture_conserves_linear_and_angular_momentum(case: str) -> None:
    w = pair_world(**CASES[case])  # type: ignore[arg-type]
    ev, pair = run_to_capture(w)
    before, after = groups(ev), coupled_motion(pair)
    for point in (np.zeros(3), np.array([-4.0, 7.0, 1.0])):
        P0 = sum((b.momentum() for b in before), np.zeros(3))
        L0 = sum((b.angular_momentum(point) for b in before), np.zeros(3))
        assert np.linalg.norm(after.momentum() - P0) <= 1e-9 * np.linalg.norm(P0)
        assert np.linalg.norm(after.angular_momentum(point) - L0) <= 1e-9 * np.linalg.norm(L0)
    ke0 = sum(b.kinetic_energy() for b in before)
    assert after.kinetic_energy() < ke0
    assert ev.result.kinetic_energy_loss_j == pytest.approx(ke0 - after.kinetic_energy(), rel=1e-6)
    # the coupled plant integrates from exactly this state
    assert pair.plant.params.inertia_kg_m2 == pytest.approx(np.diag(after.inertia_kg_m2))


def test_magnet_shear_spin_is_cancelled_by_the_orbital_term() -> None:
    """Both vehicles spin at ~0.8 rad/s (the magnets' centring shear, same sense) while their
    CGs move apart sideways; about the pair's CG the angular momentum stays the initial orbital
    one, μ r × v_rel of the 3.6 mm miss with the 0.3 m/s closing (the magnet pair acts on one
    line), and the stack starts nearly still (the old rule, the upper's rates, started it at
    0.8 rad/s)."""
    w = pair_world(**CASES["magnet-shear"])  # type: ignore[arg-type]
    c0 = np.mean([v.plant.state[0:3] for v in w.vehicles.values()], axis=0)
    _, L_start = plant_momenta(w, c0)
    mu = FLY.mass_kg / 2
    assert L_start == pytest.approx(mu * np.cross([0.003, -0.002, -0.17], [0, 0, 0.3]), abs=1e-9)
    ev, pair = run_to_capture(w)
    # the approach: internal pull, uniform gravity: L about the CG is kept by the plants (to the
    # 1 kHz ZOH of the steep pull; applied at each face the pull's couple changed it by 70 %)
    P_end = (ev.upper_state, ev.lower_state)
    c1 = 0.5 * (P_end[0].position_m + P_end[1].position_m)
    L_contact = sum(
        (
            BodyMotion.of(
                FLY.mass_kg,
                FLY.inertia_kg_m2,
                s.position_m,
                s.velocity_m_s,
                s.attitude,
                s.rates_rad_s,
            ).angular_momentum(c1)
            for s in P_end
        ),
        np.zeros(3),
    )
    assert np.linalg.norm(L_contact - L_start) < 0.03 * np.linalg.norm(L_start)
    w_up = ev.upper_state.attitude @ ev.upper_state.rates_rad_s
    assert np.linalg.norm(w_up) > 0.7
    w_c = pair.state0[9:12]
    assert np.linalg.norm(w_c) < 0.04
    assert abs(w_c[2]) < 1e-9
    # the capture keeps the groups' L (CG 5.7 mm off the vehicle CG the free plants track); it
    # differs from the plants' by O(m_a a ω) (here 1.9e-4 of 3.1e-4 kg·m²/s, 2.7 % of the
    # spin I ω): the free-flight model does not place the group CG (coupling.with_assembly)
    L_c = coupled_motion(pair).angular_momentum(coupled_motion(pair).position_m)
    assert 1e-4 < np.linalg.norm(L_c - L_contact) < 2.5e-4


def test_coupling_refuses_a_tensor_the_plant_would_truncate() -> None:
    """An asymmetric lower (Ixx ≠ Iyy) at 45° relative yaw has a product of inertia the
    diagonal-only plant would drop: couple() raises instead of integrating the wrong body."""
    asym = replace(HORC250, inertia_kg_m2=(2e-3, 1e-3, 3e-3))
    su = RigidState.of((0, 0, 2.0), (0, 0, 0), np.eye(3))
    sl = RigidState.of(
        (0, 0, 2.0 - OFFSET - 1e-9), (0, 0, 0.2), rotation_zyx(0.0, 0.0, math.pi / 4)
    )
    res = attempt_capture(HORC250, asym, su, sl)
    assert res.success and res.coupled is not None
    assert res.coupled.off_diagonal_max_kg_m2 == pytest.approx(0.5e-3, rel=1e-6)
    cfg = CouplingConfig("upper", "lower")
    y = np.zeros(16)
    with pytest.raises(CouplingError, match="products of inertia"):
        couple(cfg, res, y, y, 0.0, 1e-3, None)


def test_check_coupling_inertia_fails_fast_for_an_asymmetric_lower_only() -> None:
    cfg = CouplingConfig("upper", "lower")
    check_coupling_inertia(cfg, HORC250, HORC250)  # Ixx = Iyy: diagonal at every yaw
    check_coupling_inertia(replace(cfg, lower_active=False), HORC250, HORC250)
    asym = replace(HORC250, inertia_kg_m2=(2e-3, 1e-3, 3e-3))
    with pytest.raises(CouplingError, match="products of inertia"):
        check_coupling_inertia(cfg, HORC250, asym)


def test_a_world_with_a_pair_the_plant_cannot_couple_fails_before_flight() -> None:
    from firmware_emu.sim.world import World

    asym = replace(HORC250, inertia_kg_m2=(2e-3, 1e-3, 3e-3))
    world = World(coupling=CouplingConfig("upper", "lower"))
    world.add_vehicle("upper", HORC250)
    with pytest.raises(CouplingError, match="products of inertia"):
        world.add_vehicle("lower", asym, (1.0, 0.0, 0.0))
    ok = World(coupling=CouplingConfig("upper", "lower"))
    ok.add_vehicle("lower", HORC250)
    ok.add_vehicle("upper", HORC250, (1.0, 0.0, 0.0))  # symmetric pair: accepted, either order
