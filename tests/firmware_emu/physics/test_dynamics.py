"""Rigid-body dynamics against analytic results and the ode45-equivalent reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.physics.dynamics import (
    N_RIGID,
    PHI,
    PSI,
    THETA,
    VX,
    Plant,
    Z,
    derivative,
    simulate_reference,
    simulate_rk4,
)
from firmware_emu.physics.profiles import luukkonen_omega_fn, luukkonen_profile
from firmware_emu.physics.vehicles import (
    HORC250,
    LUUKKONEN2011,
    LUUKKONEN_DRAG_KG_S,
    G,
    MotorModel,
    Rotor,
    VehicleParams,
    plus_rotors,
    x_rotors,
)


def test_hover_speed_matches_thesis_notes() -> None:
    assert LUUKKONEN2011.hover_omega_rad_s == pytest.approx(620.6, abs=0.05)


def test_hover_at_omega_h_holds_still_for_ten_seconds() -> None:
    v = LUUKKONEN2011.with_drag(LUUKKONEN_DRAG_KG_S)
    plant = Plant(v, Plant.hover_state(v, z=2.0), ground_z=None)
    omega = np.full(4, v.hover_omega_rad_s)
    for _ in range(1000):
        plant.step_omega(omega, 0.01)
    assert plant.t == pytest.approx(10.0)
    assert np.max(np.abs(plant.state[:3] - [0, 0, 2.0])) < 1e-9
    assert np.max(np.abs(plant.state[3:12])) < 1e-9


def test_rk4_matches_solve_ivp_rk45_on_luukkonen_profile() -> None:
    v = LUUKKONEN2011.with_drag(LUUKKONEN_DRAG_KG_S)
    fn = luukkonen_omega_fn(v)
    ts, ys = simulate_rk4(v, fn, 2.0, dt=1e-3)
    ref = simulate_reference(v, fn, ts, rtol=1e-10)
    pos_err = np.max(np.abs(ys[:, :3] - ref[:, :3]))
    ang_err = np.max(np.abs(ys[:, 6:9] - ref[:, 6:9]))
    assert pos_err < 1e-6
    assert ang_err < 1e-5
    # and the run is not trivial: the vehicle moved and turned
    assert np.max(np.abs(ys[:, :3])) > 0.5
    assert np.max(np.abs(ys[:, 6:9])) > 0.1


def test_luukkonen_roll_manoeuvre_matches_double_integral_of_torque() -> None:
    """One sine period of differential thrust leaves φ = A T²/(2π), A = 4 l k ω_h d / Ixx."""
    v = LUUKKONEN2011  # drag does not act on rotation
    wh = v.hover_omega_rad_s
    _ts, ys = simulate_rk4(v, luukkonen_omega_fn(v), 1.0)
    d = 0.05 * wh
    ixx = v.inertia_kg_m2[0]
    # exact per-rotor: T4 − T2 = k((wh+d)² − (wh−d)²) = 4 k wh d
    a = v.arm_length_m * 4 * v.k_thrust * wh * d / ixx
    expected = a * 0.5**2 / (2 * math.pi)
    assert ys[-1, PHI] == pytest.approx(expected, rel=1e-3)
    # the squared speeds leave a yaw torque b·2d² sin²: ψ = (2 b d²/Izz)·T²/4
    izz = v.inertia_kg_m2[2]
    assert ys[-1, PSI] == pytest.approx(2 * v.k_torque * d**2 / izz * 0.5**2 / 4, rel=0.02)
    assert abs(ys[-1, THETA]) < 1e-3  # only through the Euler-rate coupling


def test_free_fall_is_parabolic() -> None:
    plant = Plant(LUUKKONEN2011, Plant.hover_state(LUUKKONEN2011, z=10.0), ground_z=None)
    plant.step_omega(np.zeros(4), 1.0)
    assert plant.state[Z] == pytest.approx(10.0 - 0.5 * G * 1.0, abs=1e-9)


def test_linear_drag_decays_velocity_exponentially() -> None:
    v = LUUKKONEN2011.with_drag(LUUKKONEN_DRAG_KG_S)
    y0 = Plant.hover_state(v, z=1.0)
    y0[VX] = 2.0
    plant = Plant(v, y0, ground_z=None)
    plant.step_omega(np.full(4, v.hover_omega_rad_s), 1.0)
    assert plant.state[VX] == pytest.approx(2.0 * math.exp(-0.25 / v.mass_kg), rel=1e-8)


def test_plus_layout_moments_are_thesis_eq_2_3() -> None:
    v = HORC250
    w = np.array([1000.0, 1100.0, 1200.0, 900.0])
    y = np.zeros(N_RIGID + 4)
    y[N_RIGID:] = w  # motor lag on: speeds come from the state
    dy = derivative(v, y, w)
    t = v.k_thrust * w**2
    tau = v.k_torque * w**2
    l = v.arm_length_m
    ixx, iyy, izz = v.inertia_kg_m2
    assert dy[9] * ixx == pytest.approx(l * (t[1] - t[3]), rel=1e-12)
    assert dy[10] * iyy == pytest.approx(l * (t[2] - t[0]), rel=1e-12)
    assert dy[11] * izz == pytest.approx(tau[1] + tau[3] - tau[0] - tau[2], rel=1e-12)


def test_gyroscopic_coupling_term_sign() -> None:
    """ṙ = (Mz + (Ixx − Iyy) p q)/Izz with the corrected parenthesis (3.24 [fix])."""
    v = VehicleParams(
        name="asym",
        mass_kg=1.0,
        inertia_kg_m2=(0.01, 0.02, 0.03),
        k_thrust=1e-6,
        k_torque=1e-8,
        rotors=plus_rotors(0.2),
        motor=MotorModel(omega_max_rad_s=2000.0),
    )
    y = np.zeros(N_RIGID + 4)
    y[9], y[10], y[11] = 1.0, 2.0, 3.0
    dy = derivative(v, y, np.zeros(4))
    assert dy[9] == pytest.approx((0.02 - 0.03) * 2 * 3 / 0.01)
    assert dy[10] == pytest.approx((0.03 - 0.01) * 1 * 3 / 0.02)
    assert dy[11] == pytest.approx((0.01 - 0.02) * 1 * 2 / 0.03)


def test_motor_lag_is_first_order() -> None:
    v = HORC250
    y0 = np.zeros(N_RIGID + 4)
    y0[Z] = 5.0
    plant = Plant(v, y0, ground_z=None)
    tau = v.motor.time_constant_s
    plant.step_omega(np.full(4, 1000.0), tau)
    assert plant.state[N_RIGID] == pytest.approx(1000.0 * (1 - math.exp(-1.0)), rel=1e-6)


def test_rotors_as_data_x_and_eight_rotor_bodies_hover() -> None:
    for rotors in (
        x_rotors(0.2),
        plus_rotors(0.2)
        + tuple(
            Rotor((r.position_m[0], r.position_m[1], -0.15), -r.spin) for r in plus_rotors(0.2)
        ),
    ):
        v = VehicleParams(
            name="test",
            mass_kg=1.0,
            inertia_kg_m2=(0.01, 0.01, 0.02),
            k_thrust=2e-6,
            k_torque=3e-8,
            rotors=rotors,
            motor=MotorModel(omega_max_rad_s=3000.0),
        )
        plant = Plant(v, Plant.hover_state(v, 1.0), ground_z=None)
        plant.step_omega(np.full(v.n_rotors, v.hover_omega_rad_s), 2.0)
        assert np.max(np.abs(plant.state[:12] - Plant.hover_state(v, 1.0)[:12])) < 1e-9


def test_ground_contact_records_impact_speed_of_a_drop() -> None:
    plant = Plant(HORC250, Plant.hover_state(HORC250, z=1.0), ground_z=0.0)
    plant.step([1000.0] * 4, 1.0)  # motors off: fall 1 m (motor spin-down through the lag)
    assert plant.on_ground
    assert plant.contact.steps > 0
    # terminal speed bounded by free fall; drag and spin-down make it a little lower
    assert 0.8 * math.sqrt(2 * G) < plant.contact.max_impact_speed_m_s <= math.sqrt(2 * G) + 1e-6


def test_profile_is_hover_outside_the_manoeuvres() -> None:
    wh = 620.0
    assert np.allclose(luukkonen_profile(0.0, wh), wh)
    assert np.allclose(luukkonen_profile(0.25, wh), wh)  # τ(1−τ)(1−2τ) = 0 at τ = ½
    assert np.allclose(luukkonen_profile(2.5, wh), wh)


def test_step_rejects_duration_not_multiple_of_dt() -> None:
    plant = Plant(HORC250, dt=1e-3)
    with pytest.raises(ValueError, match="multiple"):
        plant.step_omega(np.zeros(4), 0.0015)
