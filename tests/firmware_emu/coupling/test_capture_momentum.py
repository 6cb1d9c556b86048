"""Capture as a perfectly inelastic rigid collision: linear and angular momentum kept, energy
lost (impact.inelastic_capture, capture.attempt_capture), and the coupled inertia tensor that
the diagonal-only plant may integrate (CoupledBody.integrator_params)."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from firmware_emu.coupling.body import (
    DEFAULT_ASSEMBLY,
    CouplingAssembly,
    assembly_arm_m,
    couple_bodies,
    with_assembly,
)
from firmware_emu.coupling.capture import CaptureResult, RigidState, attempt_capture
from firmware_emu.coupling.errors import CouplingError
from firmware_emu.coupling.impact import BodyMotion, inelastic_capture
from firmware_emu.physics.rotations import rot_z, rotation_zyx
from firmware_emu.physics.vehicles import HORC250, VEHICLES

OFFSET = 0.15
FLY = with_assembly(HORC250)  # what each vehicle of the pair flies as (0.57 kg)
E_GROUP = DEFAULT_ASSEMBLY.mass_kg * assembly_arm_m(OFFSET) / FLY.mass_kg  # 5.7 mm


def totals(bodies: list[BodyMotion], point: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    P = sum((b.momentum() for b in bodies), np.zeros(3))
    L = sum((b.angular_momentum(point) for b in bodies), np.zeros(3))
    return P, L, sum(b.kinetic_energy() for b in bodies)


# ---------------------------------------------------------------------------
# the pure rigid capture, by hand


@pytest.mark.parametrize("ixx", [1e-3, 1e-9])
def test_two_equal_bodies_passing_offset_vertically_spin_up_as_by_hand(ixx: float) -> None:
    """Bodies m at z = ±d/2 moving at ±u along x: L = m d u about y (both orbital terms
    add), I_yy = 2 Ixx + m d²/2, so ω_y = m d u/(2 Ixx + m d²/2); point-like (Ixx → 0): ω = 2u/d
    and no energy is lost (the two points already moved as one rigidly rotating body)."""
    m, d, u, izz = 0.5, 0.2, 0.4, 2e-3
    inertia = np.diag([ixx, ixx, izz])
    eye = np.eye(3)
    up = BodyMotion.of(m, inertia, (1.0, 2.0, 3.0 + d / 2), (u, 0, 0), eye, (0, 0, 0))
    lo = BodyMotion.of(m, inertia, (1.0, 2.0, 3.0 - d / 2), (-u, 0, 0), eye, (0, 0, 0))
    i_yy = 2 * ixx + m * d * d / 2
    combined = np.diag([i_yy, i_yy, 2 * izz])
    after = inelastic_capture([up, lo], combined, eye)
    w_y = m * d * u / i_yy
    assert after.rates_rad_s == pytest.approx([0.0, w_y, 0.0], abs=1e-12)
    assert after.position_m == pytest.approx([1.0, 2.0, 3.0])
    assert after.velocity_m_s == pytest.approx([0.0, 0.0, 0.0], abs=1e-15)
    ke_before = m * u * u
    ke_after = 0.5 * i_yy * w_y**2
    assert after.kinetic_energy() == pytest.approx(ke_after, rel=1e-12)
    assert after.kinetic_energy() == pytest.approx((m * d * u) ** 2 / (2 * i_yy), rel=1e-12)
    if ixx < 1e-6:
        assert w_y == pytest.approx(2 * u / d, rel=1e-6)  # 4 rad/s
        assert after.kinetic_energy() == pytest.approx(ke_before, rel=1e-6)
    else:
        assert w_y == pytest.approx(0.04 / (2e-3 + 0.01), rel=1e-12)  # 3.33 rad/s, not 4
        assert after.kinetic_energy() < 0.85 * ke_before  # 1/6 of the energy lost


def test_rigid_capture_uses_the_full_tensor_and_attitude() -> None:
    """L in inertial axes, ω = I⁻¹ Rᵀ L with a non-diagonal I and a rotated body."""
    R = rotation_zyx(0.2, -0.1, 0.7)
    inertia = np.array([[3e-3, 4e-4, -2e-4], [4e-4, 2e-3, 1e-4], [-2e-4, 1e-4, 5e-3]])
    a = BodyMotion.of(0.4, (1e-3, 2e-3, 3e-3), (0.1, 0, 0.2), (0.3, -0.1, 0.2), R, (1, -2, 0.5))
    b = BodyMotion.of(0.7, inertia, (-0.05, 0.02, 0), (-0.2, 0.4, 0.1), R.T, (0.3, 0.1, -1.0))
    after = inelastic_capture([a, b], inertia * 3, R)
    for point in (np.zeros(3), np.array([5.0, -3.0, 2.0])):
        P0, L0, _ = totals([a, b], point)
        assert after.momentum() == pytest.approx(P0, rel=1e-12)
        assert after.angular_momentum(point) == pytest.approx(L0, rel=1e-12)
    assert R @ (3 * inertia) @ after.rates_rad_s == pytest.approx(
        sum((x.angular_momentum(after.position_m) for x in (a, b)), np.zeros(3)), rel=1e-12
    )


def test_rigid_capture_refuses_a_bad_tensor() -> None:
    b = BodyMotion.of(1.0, (1, 1, 1), (0, 0, 0), (0, 0, 0), np.eye(3), (0, 0, 0))
    with pytest.raises(CouplingError, match="positive definite"):
        inelastic_capture([b], np.diag([1.0, -1.0, 1.0]), np.eye(3))
    with pytest.raises(CouplingError, match="no bodies"):
        inelastic_capture([], np.eye(3), np.eye(3))


# ---------------------------------------------------------------------------
# attempt_capture: the two vehicle groups at contact


def contact_states(
    miss: tuple[float, float],
    v1: tuple[float, float, float],
    v_rel: tuple[float, float, float],
    w1: tuple[float, float, float],
    w2: tuple[float, float, float],
    R1: np.ndarray,
    R2: np.ndarray,
    gap: float = 1e-9,
) -> tuple[RigidState, RigidState]:
    p1 = np.array([0.4, -0.7, 1.5])
    f2 = p1 + R1 @ [miss[0], miss[1], -OFFSET / 2 - gap]
    p2 = f2 - R2 @ [0, 0, OFFSET / 2]
    v2 = np.asarray(v1) + R1 @ np.asarray(v_rel)
    return RigidState.of(p1, v1, R1, w1), RigidState.of(p2, v2, R2, w2)


def groups_by_hand(su: RigidState, sl: RigidState, res: CaptureResult) -> list[BodyMotion]:
    """Each vehicle + assembly: CG 5.7 mm toward the other vehicle, with_assembly's inertia;
    the lower where the last 1 nm of pull-in leaves it (thesis 2.16: faces touching, v2 + v_d,
    v_d ≈ 1e-7 m/s here, the impulse of the station-holding upper's thrust)."""
    assert res.disturbance is not None
    shift = res.gap_m * su.attitude[:, 2]
    v_d = np.asarray(res.disturbance.v_d_inertial_m_s)
    out = []
    for s, sign, dp, dv in ((su, -1.0, 0.0, 0.0), (sl, 1.0, shift, v_d)):
        e = np.array([0, 0, sign * E_GROUP])
        p = s.position_m + dp + s.attitude @ e
        v = s.velocity_m_s + dv + s.attitude @ np.cross(s.rates_rad_s, e)
        out.append(BodyMotion.of(FLY.mass_kg, FLY.inertia_kg_m2, p, v, s.attitude, s.rates_rad_s))
    return out


def after_of(res: CaptureResult, R1: np.ndarray) -> BodyMotion:
    """The coupled body's motion a successful capture starts (axes = the upper's)."""
    assert res.coupled is not None and res.position_m is not None and res.v3_m_s is not None
    assert res.rates_rad_s is not None
    I = np.asarray(res.coupled.inertia_full_kg_m2)
    m = res.coupled.params.mass_kg
    return BodyMotion.of(m, I, res.position_m, res.v3_m_s, R1, res.rates_rad_s)


RES_R1 = rotation_zyx(0.06, -0.04, 0.8)


def test_capture_off_axis_conserves_linear_and_angular_momentum_and_loses_energy() -> None:
    """Different rates, lateral relative speed, miss, tilt and yaw: P and L (about two fixed
    points) before = after to 1e-9, energy lost. Before is computed by hand here."""
    R2 = RES_R1 @ rotation_zyx(0.05, -0.03, 1.1)
    su, sl = contact_states(
        miss=(0.004, -0.006),
        v1=(0.6, -0.2, 0.1),
        v_rel=(0.15, -0.1, 0.5),
        w1=(0.3, -0.5, 0.8),
        w2=(-0.6, 0.2, -0.4),
        R1=RES_R1,
        R2=R2,
    )
    res = attempt_capture(HORC250, HORC250, su, sl)
    assert res.success, res.message
    assert res.coupled is not None and res.rates_rad_s is not None
    before = groups_by_hand(su, sl, res)
    after = after_of(res, RES_R1)
    assert after.mass_kg == pytest.approx(2 * FLY.mass_kg, rel=1e-12)
    for point in (np.zeros(3), np.array([3.0, -2.0, 10.0])):
        P0, L0, ke0 = totals(before, point)
        P1, L1 = after.momentum(), after.angular_momentum(point)
        assert np.linalg.norm(P1 - P0) <= 1e-9 * np.linalg.norm(P0)
        assert np.linalg.norm(L1 - L0) <= 1e-9 * np.linalg.norm(L0)
    ke1 = after.kinetic_energy()
    assert ke1 < ke0
    assert res.kinetic_energy_loss_j == pytest.approx(ke0 - ke1, rel=1e-9)
    assert res.kinetic_energy_loss_j > 0.01  # the 0.5 m/s closing alone: ½ μ v² = 0.036 J
    # the old rule (the coupled body takes the upper's rates) is far from this
    assert np.linalg.norm(res.rates_rad_s - np.asarray(su.rates_rad_s)) > 0.3


def test_capture_of_a_pair_already_moving_as_one_body_changes_nothing() -> None:
    """Seated on the axis, same angular velocity, velocities of one rigid body: the capture
    leaves the rates and CG motion as they are and dissipates nothing. This checks that the
    groups' CG offset and inertia at contact match the coupled body's mass distribution."""
    w = np.array([0.4, -0.3, 0.9])  # in the upper's (= coupled) axes
    psi = 0.7
    body = couple_bodies(HORC250, HORC250, OFFSET, psi)
    c_pos, c_vel = np.array([2.0, 1.0, 3.0]), np.array([0.5, -0.2, 0.3])
    R1 = RES_R1
    states = []
    for m, rates in ((body.upper, w), (body.lower, rot_z(psi).T @ w)):
        r = np.asarray(m.cg_offset_m)
        states.append(
            RigidState.of(c_pos + R1 @ r, c_vel + R1 @ np.cross(w, r), R1 @ rot_z(m.yaw_rad), rates)
        )
    res = attempt_capture(HORC250, HORC250, states[0], states[1])
    assert res.success and res.rates_rad_s is not None
    assert res.rates_rad_s == pytest.approx(w, abs=1e-9)
    assert res.position_m == pytest.approx(c_pos, abs=1e-9)
    assert res.v3_m_s == pytest.approx(c_vel, abs=1e-9)
    assert abs(res.kinetic_energy_loss_j) < 1e-9


def test_capture_without_rates_keeps_the_momentum_transfer_velocity() -> None:
    """Zero rates: V3 is the thesis's (m1 V1 + m2 V2)/(m1 + m2); the orbital term alone spins
    the stack: a 0.3 m/s lateral relative speed at 0.15 m gives ω ≈ μ d v / I_yy."""
    su, sl = contact_states(
        (0, 0), (0.2, 0, 0), (0.3, 0, 0), (0, 0, 0), (0, 0, 0), np.eye(3), np.eye(3)
    )
    res = attempt_capture(HORC250, HORC250, su, sl)
    assert res.success and res.rates_rad_s is not None and res.coupled is not None
    assert res.v3_m_s == pytest.approx([0.35, 0, 0], abs=2e-4)  # + v_d/2 along z
    # groups 0.15 − 2 × 5.7 mm apart; lower moving +x below the CG → negative spin about y
    d = OFFSET - 2 * E_GROUP
    mu = FLY.mass_kg / 2
    i_yy = res.coupled.inertia_full_kg_m2[1][1]
    assert res.rates_rad_s == pytest.approx([0, -mu * d * 0.3 / i_yy, 0], rel=1e-9, abs=1e-12)
    assert res.rates_rad_s[1] == pytest.approx(-1.39, abs=0.01)


# ---------------------------------------------------------------------------
# the coupled inertia tensor


def test_every_configuration_we_build_has_a_diagonal_inertia_tensor() -> None:
    """The world couples on the upper's axis (the lower seats concentrically) any registered
    vehicle over any, at any relative yaw, active or passive; every registered vehicle has
    Ixx = Iyy, so R_z diag(a, a, c) R_zᵀ = diag(a, a, c) and the parallel-axis terms of masses
    on one vertical line are diagonal: no product of inertia above rounding (~1e-20)."""
    for v in VEHICLES.values():
        assert v.inertia_kg_m2[0] == v.inertia_kg_m2[1], v.name  # the premise
    yaws = np.linspace(-math.pi, math.pi, 73)
    worst = 0.0
    for (u, lo), psi, off, active in itertools.product(
        itertools.product(VEHICLES.values(), repeat=2), yaws, (0.11, 0.15, 0.3), (True, False)
    ):
        if active and (u.k_thrust != lo.k_thrust or u.motor != lo.motor):
            continue
        b = couple_bodies(u, lo, off, float(psi), active)
        worst = max(worst, b.off_diagonal_max_kg_m2)
        assert b.integrator_params() is b.params
    assert worst < 1e-12


def test_integrator_params_refuse_products_of_inertia() -> None:
    with pytest.raises(CouplingError, match="products of inertia"):
        couple_bodies(HORC250, HORC250, OFFSET, lateral_offset_m=(0.01, 0.0)).integrator_params()
    asym = replace(HORC250, inertia_kg_m2=(2e-3, 1e-3, 3e-3))
    with pytest.raises(CouplingError, match="products of inertia"):
        couple_bodies(HORC250, asym, OFFSET, math.pi / 4).integrator_params()
    # at 90° the asymmetric lower's axes are swapped, still principal
    b90 = couple_bodies(HORC250, asym, OFFSET, math.pi / 2)
    assert b90.integrator_params() is b90.params


def test_point_like_assemblies_give_the_two_body_formula() -> None:
    """Massless assemblies: group CG = vehicle CG; the capture of two equal vehicles passing
    each other laterally at ±u, 0.15 m apart, spins the stack at m d u/(2 Ixx + m d²/2)."""
    light = CouplingAssembly(mass_kg=0.0)
    u = 0.25
    su = RigidState.of((0, 0, 2.0), (u, 0, 0), np.eye(3))
    sl = RigidState.of((0, 0, 2.0 - OFFSET - 1e-12), (-u, 0, 0), np.eye(3))
    res = attempt_capture(HORC250, HORC250, su, sl, assembly=light)
    assert res.success and res.rates_rad_s is not None
    m, ixx = HORC250.mass_kg, HORC250.inertia_kg_m2[0]
    w_y = m * OFFSET * u / (2 * ixx + m * OFFSET**2 / 2)
    assert res.rates_rad_s == pytest.approx([0, w_y, 0], rel=1e-6, abs=1e-12)
    assert res.position_m == pytest.approx([0, 0, 2.0 - OFFSET / 2], abs=1e-9)
    assert res.kinetic_energy_loss_j == pytest.approx(
        m * u * u - 0.5 * (2 * ixx + m * OFFSET**2 / 2) * w_y**2, abs=1e-7
    )
