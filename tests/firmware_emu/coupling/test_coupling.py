"""Coupled rigid body, thesis moment model, magnet capture, momentum transfer (thesis 2.2–2.3)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from firmware_emu.coupling.body import (
    DEFAULT_ASSEMBLY,
    CouplingAssembly,
    couple_bodies,
    gravity_moment_about,
    thesis_offset_moment,
)
from firmware_emu.coupling.capture import (
    CaptureFailure,
    RigidState,
    attempt_capture,
    capture_envelope,
)
from firmware_emu.coupling.errors import CouplingError
from firmware_emu.coupling.impact import capture_disturbance, momentum_transfer
from firmware_emu.physics.rotations import rot_z
from firmware_emu.physics.vehicles import HORC250, LUUKKONEN2011, G, MotorModel

M = HORC250.mass_kg  # 0.52
MA = DEFAULT_ASSEMBLY.mass_kg  # 0.05
M2 = M + MA  # lower group mass


def euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Thesis 2.1, Z-Y-X."""
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


# ---------------------------------------------------------------------------
# coupled body


def test_two_horc250_mass_cg_inertia_by_hand() -> None:
    b = couple_bodies(HORC250, HORC250, offset_m=0.15)
    # by hand, upper frame: vehicles at z = 0 and -0.15; assemblies midway along their stand-offs,
    # (0.055 + 0.075)/2 = 0.065 m from their vehicle toward the other: z = -0.065 and -0.085
    m_t = 2 * 0.52 + 2 * 0.05
    zc = (0.52 * 0 + 0.05 * -0.065 + 0.05 * -0.085 + 0.52 * -0.15) / m_t
    assert m_t == pytest.approx(1.14)
    assert zc == pytest.approx(-0.075)
    assert b.params.mass_kg == pytest.approx(m_t)
    assert b.upper.cg_offset_m == pytest.approx((0, 0, 0.075))
    assert b.lower.cg_offset_m == pytest.approx((0, 0, -0.075))
    ixx, _, izz = HORC250.inertia_kg_m2
    ixx_c = 2 * ixx + 2 * 0.52 * 0.075**2 + 2 * 0.05 * 0.010**2
    izz_c = 2 * izz  # all masses on the z axis
    assert b.params.inertia_kg_m2 == pytest.approx((ixx_c, ixx_c, izz_c), rel=1e-12)
    assert ixx_c == pytest.approx(8.518e-3, rel=1e-3)
    assert b.off_diagonal_max_kg_m2 == pytest.approx(0.0, abs=1e-15)
    # rotors: upper's 4 then lower's 4, each at its own hub height above/below the combined CG
    assert b.params.n_rotors == 8 and b.params.name == "coupled"
    assert b.rotor_owner == ("upper",) * 4 + ("lower",) * 4
    assert b.params.rotors[0].position_m == pytest.approx((0.125, 0, 0.075))
    assert b.params.rotors[5].position_m == pytest.approx((0, 0.125, -0.075))
    assert [r.spin for r in b.params.rotors] == [r.spin for r in HORC250.rotors] * 2
    assert b.params.drag_kg_s == pytest.approx((0.2, 0.2, 0.2))


def test_lateral_offset_shows_up_as_product_of_inertia() -> None:
    b = couple_bodies(HORC250, HORC250, 0.15, lateral_offset_m=(0.01, 0.0))
    I = np.asarray(b.inertia_full_kg_m2)
    up, lo = np.asarray(b.upper.cg_offset_m), np.asarray(b.lower.cg_offset_m)
    # assemblies sit on their vehicle's axis 0.065 m toward the other vehicle
    DZ = np.array([0.0, 0.0, 0.065])
    masses = [(M, up), (M, lo), (MA, up - DZ), (MA, lo + DZ)]
    ixz = -sum(m * p[0] * p[2] for m, p in masses)
    assert I[0, 2] == pytest.approx(ixz) and I[2, 0] == pytest.approx(ixz)
    assert b.off_diagonal_max_kg_m2 == pytest.approx(abs(ixz))
    assert abs(ixz) > 1e-5


def test_relative_yaw_45_keeps_plus_layout_diagonal_and_rotates_lower_rotors() -> None:
    b0 = couple_bodies(HORC250, HORC250, 0.15, 0.0)
    b45 = couple_bodies(HORC250, HORC250, 0.15, math.pi / 4)
    assert np.allclose(b45.inertia_full_kg_m2, b0.inertia_full_kg_m2, rtol=1e-12, atol=1e-18)
    assert b45.off_diagonal_max_kg_m2 < 1e-18
    c = 0.125 / math.sqrt(2)
    assert b45.params.rotors[4].position_m == pytest.approx((c, c, -0.075))
    assert b45.params.rotors[5].position_m == pytest.approx((-c, c, -0.075))
    assert b45.lower.yaw_rad == pytest.approx(math.pi / 4)


def test_relative_yaw_rotates_an_asymmetric_lower_inertia() -> None:
    a, bb, cc = 2e-3, 1e-3, 3e-3
    lower = replace(HORC250, inertia_kg_m2=(a, bb, cc))
    psi = math.pi / 4
    b = couple_bodies(HORC250, lower, 0.15, psi)
    ref = couple_bodies(HORC250, replace(HORC250, inertia_kg_m2=(0.0, 0.0, 0.0)), 0.15, psi)
    dI = np.asarray(b.inertia_full_kg_m2) - np.asarray(ref.inertia_full_kg_m2)
    cs, sn = math.cos(psi), math.sin(psi)
    assert dI[0, 0] == pytest.approx(a * cs**2 + bb * sn**2)
    assert dI[1, 1] == pytest.approx(a * sn**2 + bb * cs**2)
    assert dI[0, 1] == pytest.approx((a - bb) * sn * cs)
    assert b.off_diagonal_max_kg_m2 == pytest.approx(0.5e-3)


def test_passive_lower_is_dead_weight_with_four_rotors() -> None:
    act = couple_bodies(HORC250, HORC250, 0.15, 0.3, True)
    pas = couple_bodies(HORC250, HORC250, 0.15, 0.3, False)
    assert pas.params.n_rotors == 4 and pas.lower.rotor_indices == () and not pas.lower.active
    assert pas.params.mass_kg == act.params.mass_kg
    assert pas.params.inertia_kg_m2 == act.params.inertia_kg_m2
    # hover needs the whole stack's weight on the upper's 4 rotors
    assert pas.params.hover_omega_rad_s == pytest.approx(
        math.sqrt(1.14 * G / (4 * HORC250.k_thrust))
    )


def test_mismatched_rotor_constants_raise_unless_lower_is_passive() -> None:
    with pytest.raises(CouplingError, match="lower_active=False"):
        couple_bodies(HORC250, LUUKKONEN2011)
    with pytest.raises(CouplingError):
        couple_bodies(HORC250, HORC250.with_motor(MotorModel(omega_max_rad_s=1900.0)))
    b = couple_bodies(HORC250, LUUKKONEN2011, lower_active=False)
    assert b.params.k_thrust == HORC250.k_thrust
    with pytest.raises(CouplingError, match="linkage"):
        couple_bodies(HORC250, HORC250, offset_m=0.10)


def test_each_imu_sees_the_shared_motion_rotated_by_its_yaw() -> None:
    b = couple_bodies(HORC250, HORC250, 0.15, math.radians(30))
    R = euler(0.1, -0.2, 0.7)
    assert np.allclose(b.upper.attitude(R), R)
    assert np.allclose(b.lower.attitude(R), R @ rot_z(math.radians(30)))
    w = np.array([0.3, -0.1, 0.5])
    w_l = b.lower.rates(w)
    assert np.allclose(b.lower.attitude(R) @ w_l, R @ w)  # same inertial angular velocity
    p, v = np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.0, 0.0])
    assert np.allclose(b.lower.position(p, R), p + R @ [0, 0, -0.075])
    assert np.allclose(b.upper.velocity(v, w, R), v + R @ np.cross(w, [0, 0, 0.075]))


# ---------------------------------------------------------------------------
# thesis moment model (2.8–2.13)


@pytest.mark.parametrize("att", [(0.2, 0.0, 0.0), (0.0, -0.3, 0.0), (0.25, 0.15, 1.2)])
@pytest.mark.parametrize("mass_kg", [0.05, 0.0])
def test_thesis_M2_equals_weight_moment_of_exact_body_static(
    att: tuple[float, float, float], mass_kg: float
) -> None:
    asm = replace(DEFAULT_ASSEMBLY, mass_kg=mass_kg)
    b = couple_bodies(HORC250, HORC250, 0.15, 0.4, assembly=asm)
    R = euler(*att)
    # vehicle 1 = upper with its assembly; the offset mass m2 = lower with its assembly
    r1 = np.asarray(b.upper.group_cg_m)
    r_cg = np.asarray(b.lower.group_cg_m) - r1
    exact = gravity_moment_about(b, r1, R)
    thesis = thesis_offset_moment(r_cg, R, b.lower.group_mass_kg)
    assert np.allclose(exact, thesis, rtol=1e-12, atol=1e-14)
    assert np.linalg.norm(thesis) > 0.05  # a real moment when tilted
    assert np.allclose(gravity_moment_about(b, np.zeros(3), R), 0.0)  # none about the CG


def test_thesis_model_adds_a_pendulum_torque_the_free_body_lacks() -> None:
    """Where the formulations part: Euler's equation about vehicle 1's CG.

    Tilted, no rates, all 8 rotors at equal thrust. Exact rigid body about the combined CG:
    the thrusts' moment is zero, so α = 0. About vehicle 1's CG P the exact balance is
    ``I_P α + m_T r_c × a_P = M1_P + M2``; the thesis drops ``m_T r_c × a_P`` and gets
    α = I_P⁻¹ M2 ≠ 0, a restoring torque as if the stack hung from a fixed pivot at P.
    """
    b = couple_bodies(HORC250, HORC250, 0.15, 0.0, assembly=replace(DEFAULT_ASSEMBLY, mass_kg=0))
    R = euler(0.2, 0.1, 0.0)
    T = b.params.mass_kg * G / 8
    m_t = b.params.mass_kg
    pos = np.array([r.position_m for r in b.params.rotors])
    F = np.array([0.0, 0.0, 8 * T])
    M_cg = sum(np.cross(p, [0, 0, T]) for p in pos)
    I_c = np.diag(b.params.inertia_kg_m2)
    assert np.allclose(np.linalg.solve(I_c, M_cg), 0.0, atol=1e-12)  # exact: no rotation

    P = np.asarray(b.upper.cg_offset_m)
    M1_P = sum(np.cross(p - P, [0, 0, T]) for p in pos)  # thesis 2.12 (z offsets drop out)
    assert np.allclose(M1_P, M_cg)
    r_cg = -P  # combined CG from P
    M2 = thesis_offset_moment(np.asarray(b.lower.cg_offset_m) - P, R, HORC250.mass_kg)
    g_b = R.T @ [0, 0, -G]
    a_P = g_b + F / m_t  # body-frame acceleration of P (α = 0, no rates)
    inertial_term = m_t * np.cross(r_cg, a_P)
    assert np.allclose(M1_P + M2 - inertial_term, 0.0, atol=1e-12)  # exact about P: α = 0
    I_P = I_c + m_t * (r_cg @ r_cg * np.eye(3) - np.outer(r_cg, r_cg))
    alpha_thesis = np.linalg.solve(I_P, M1_P + M2)
    assert np.linalg.norm(alpha_thesis) > 10.0  # rad/s² of spurious angular acceleration


# ---------------------------------------------------------------------------
# magnet and impact model (2.14–2.17)


def test_magnet_force_law() -> None:
    a = DEFAULT_ASSEMBLY
    assert a.magnet_diameter_m == pytest.approx(0.028575)
    assert a.magnet_force(0.0) == pytest.approx(31.1, abs=0.1)
    assert a.magnet_force(a.softening_m) == pytest.approx(a.pull_at_contact_n / 4)
    assert a.magnet_force(a.range_m) < 0.05 * M2 * G
    assert a.magnet_force(a.range_m + 1e-6) == 0.0
    assert a.holding_force(0.0) == pytest.approx(a.pull_at_contact_n)
    assert a.holding_force(a.magnet_diameter_m) == 0.0


@pytest.mark.parametrize(("gap", "v0"), [(0.05, 0.0), (0.05, 0.3), (0.02, 0.8), (0.01, -0.2)])
def test_work_energy_matches_integration(gap: float, v0: float) -> None:
    d = capture_disturbance(DEFAULT_ASSEMBLY, M2, gap_m=gap, closing_speed_m_s=v0)
    assert d.captured
    assert d.v_d_m_s == pytest.approx(d.v_d_work_m_s, rel=0.01)
    # closed form of the integral: F_c δ0 δ/(δ + δ0)
    a = DEFAULT_ASSEMBLY
    w = a.pull_at_contact_n * a.softening_m * gap / (gap + a.softening_m)
    assert d.impact_speed_m_s == pytest.approx(math.sqrt(v0 * v0 + 2 * w / M2), rel=1e-6)


def test_disturbance_from_rest_by_hand() -> None:
    d = capture_disturbance(DEFAULT_ASSEMBLY, M2)
    w = 31.138 * 0.004 * 0.05 / 0.054  # ≈ 0.115 J
    assert d.v_d_m_s == pytest.approx(math.sqrt(2 * w / 0.57), rel=1e-3)
    assert d.v_d_m_s == pytest.approx(0.636, abs=0.002)


def test_disturbance_is_along_the_upper_body_z() -> None:
    R = euler(0.3, -0.2, 0.9)
    d = capture_disturbance(DEFAULT_ASSEMBLY, M2, R)
    assert np.allclose(d.v_d_inertial_m_s, R @ [0, 0, d.v_d_m_s])  # thesis 2.17


def test_slow_separation_is_pulled_back_fast_escapes() -> None:
    a = DEFAULT_ASSEMBLY
    depth = a.magnet_work(a.range_m) - a.magnet_work(0.01)  # well left between 10 mm and range
    v_esc = math.sqrt(2 * depth / M2)
    assert capture_disturbance(a, M2, gap_m=0.01, closing_speed_m_s=-0.9 * v_esc).captured
    assert not capture_disturbance(a, M2, gap_m=0.01, closing_speed_m_s=-1.1 * v_esc).captured


# ---------------------------------------------------------------------------
# capture


def states(
    gap: float = 0.03,
    miss: tuple[float, float] = (0.0, 0.0),
    v1: tuple[float, float, float] = (0.0, 0.0, 0.0),
    v_rel: tuple[float, float, float] = (0.0, 0.0, 0.0),
    R1: np.ndarray | None = None,
    R2_rel: np.ndarray | None = None,
    offset: float = 0.15,
) -> tuple[RigidState, RigidState]:
    R1 = np.eye(3) if R1 is None else R1
    R2 = R1 @ (np.eye(3) if R2_rel is None else R2_rel)
    p1 = np.array([1.0, -1.0, 2.0])
    f1 = p1 + R1 @ [0, 0, -offset / 2]
    f2 = f1 + R1 @ [miss[0], miss[1], -gap]
    p2 = f2 - R2 @ [0, 0, offset / 2]
    v2 = np.asarray(v1) + R1 @ np.asarray(v_rel)
    return RigidState.of(p1, v1, R1), RigidState.of(p2, v2, R2)


def test_envelope_values_from_geometry_and_weight() -> None:
    env = capture_envelope(DEFAULT_ASSEMBLY, M2)
    hold = 2 * M2 * G
    assert env.hold_force_n == pytest.approx(hold)
    assert DEFAULT_ASSEMBLY.holding_force(env.lateral_max_m) == pytest.approx(hold)
    assert env.lateral_max_m == pytest.approx(0.0151, abs=2e-4)  # ≈ one magnet radius
    gap = 0.004 * (math.sqrt(DEFAULT_ASSEMBLY.pull_at_contact_n / hold) - 1)
    assert env.tilt_max_rad == pytest.approx(math.asin(gap / 0.0142875))
    assert math.degrees(env.tilt_max_rad) == pytest.approx(10.8, abs=0.1)
    v_esc = capture_disturbance(DEFAULT_ASSEMBLY, M2).v_d_m_s
    assert env.impact_speed_max_m_s == pytest.approx(v_esc / 0.5, rel=1e-6)
    assert env.closing_speed_max_m_s == pytest.approx(v_esc * math.sqrt(3), rel=1e-6)
    with pytest.raises(CouplingError, match="stronger magnet"):
        capture_envelope(CouplingAssembly(pull_at_contact_n=5.0), M2)


def test_capture_in_hover_succeeds_with_V3_by_hand() -> None:
    up, lo = states(gap=DEFAULT_ASSEMBLY.range_m)
    res = attempt_capture(HORC250, HORC250, up, lo)
    assert res.success and res.reason is None and res.coupled is not None
    assert res.disturbance is not None and res.v3_m_s is not None and res.position_m is not None
    assert res.v3_m_s == pytest.approx([0, 0, 0.57 * 0.6361 / 1.14], abs=1e-4)
    # the upper holds station: the combined CG is 0.075 m below it
    assert res.position_m == pytest.approx([1.0, -1.0, 2.0 - 0.075])


def test_momentum_conserved_across_capture() -> None:
    R1 = euler(0.1, -0.05, 0.6)
    up, lo = states(
        gap=0.02,
        miss=(0.004, -0.003),
        v1=(0.8, -0.3, 0.1),
        v_rel=(0.02, 0.01, 0.2),
        R1=R1,
        R2_rel=euler(0.03, 0.02, 0.9),
    )
    res = attempt_capture(HORC250, HORC250, up, lo)
    assert res.success and res.coupled is not None and res.disturbance is not None
    assert res.v3_m_s is not None
    m1, m2, m_t = M + MA, M + MA, res.coupled.params.mass_kg
    assert m_t == pytest.approx(m1 + m2)
    before = m1 * up.velocity_m_s + m2 * (
        lo.velocity_m_s + np.asarray(res.disturbance.v_d_inertial_m_s)
    )
    assert np.allclose(m_t * res.v3_m_s, before, rtol=1e-12)
    assert np.allclose(
        res.v3_m_s,
        momentum_transfer(
            m1, up.velocity_m_s, m2, lo.velocity_m_s, res.disturbance.v_d_inertial_m_s
        ),
    )
    assert res.relative_yaw_rad == pytest.approx(0.9, abs=0.01)
    assert res.coupled.lower.yaw_rad == res.relative_yaw_rad
    assert res.closing_speed_m_s == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("kwargs", "reason"),
    [
        ({"gap": 0.06}, CaptureFailure.OUT_OF_RANGE),
        ({"gap": -0.01}, CaptureFailure.WRONG_SIDE),
        ({"R2_rel": euler(0.2, 0.0, 0.0)}, CaptureFailure.TILT),
        ({"miss": (0.012, 0.012)}, CaptureFailure.LATERAL_MISS),
        ({"miss": (0.01, 0.0), "v_rel": (0.1, 0.0, 0.0)}, CaptureFailure.LATERAL_DRIFT),
        ({"gap": 0.01, "v_rel": (0.0, 0.0, -0.5)}, CaptureFailure.ESCAPED),
        ({"v_rel": (0.0, 0.0, 1.3)}, CaptureFailure.BOUNCE),
    ],
)
def test_capture_outside_envelope_fails_with_the_reason(
    kwargs: dict[str, object], reason: CaptureFailure
) -> None:
    up, lo = states(**kwargs)  # type: ignore[arg-type]
    res = attempt_capture(HORC250, HORC250, up, lo)
    assert not res.success
    assert res.reason is reason
    assert res.message.startswith(reason.value)
    assert res.coupled is None and res.v3_m_s is None


@pytest.mark.parametrize(
    "kwargs",
    [
        {"R2_rel": euler(0.15, 0.0, 0.0)},
        {"miss": (0.01, 0.01)},
        {"miss": (0.01, 0.0), "v_rel": (-0.05, 0.0, 0.0)},
        {"gap": 0.01, "v_rel": (0.0, 0.0, -0.15)},
        {"v_rel": (0.0, 0.0, 1.0)},
    ],
)
def test_capture_just_inside_envelope_succeeds(kwargs: dict[str, object]) -> None:
    up, lo = states(**kwargs)  # type: ignore[arg-type]
    res = attempt_capture(HORC250, HORC250, up, lo)
    assert res.success, res.message
    assert res.tilt_rad <= res.envelope.tilt_max_rad
    assert res.final_miss_m <= res.envelope.lateral_max_m
