"""Momentum theory, coaxial power and wake thrust loss against the thesis (2.3.3, table 2.2)."""

from __future__ import annotations

import itertools
import math

import pytest

from firmware_emu.coupling.aero import (
    TABLE_2_2_DISK_AREA_M2,
    TABLE_2_2_RHO,
    TABLE_2_2_THRUST_PER_ROTOR_N,
    air_density,
    coaxial_hover,
    coaxial_power_factor,
    disk_area,
    ideal_power_hover,
    induced_velocity_climb,
    induced_velocity_hover,
)
from firmware_emu.coupling.errors import AeroError
from firmware_emu.coupling.wake import (
    HORC_PROP,
    disk_overlap_fraction,
    fixed_speed_thrust_ratio,
    slipstream,
    wake_thrust_factor,
    wake_thrust_factors,
)
from firmware_emu.physics.vehicles import HORC250, G

KT = HORC250.k_thrust
T_HOVER = HORC250.mass_kg * G / 4.0  # per rotor [N]
R = HORC_PROP.radius_m


def test_air_density_of_the_lab_is_1_14() -> None:
    assert air_density(97.8e3, 298.15) == pytest.approx(1.14, abs=0.005)
    assert disk_area(0.127) == pytest.approx(TABLE_2_2_DISK_AREA_M2, rel=0.01)


def test_induced_velocity_of_table_2_2_is_6_65() -> None:
    v = induced_velocity_hover(TABLE_2_2_THRUST_PER_ROTOR_N, TABLE_2_2_RHO, TABLE_2_2_DISK_AREA_M2)
    assert v == pytest.approx(6.65, rel=0.01)


def test_ideal_power_is_thrust_to_three_halves() -> None:
    rho, a, t = TABLE_2_2_RHO, TABLE_2_2_DISK_AREA_M2, TABLE_2_2_THRUST_PER_ROTOR_N
    assert ideal_power_hover(t, rho, a) == pytest.approx(t**1.5 / math.sqrt(2 * rho * a))


def test_climb_induced_velocity_satisfies_momentum_and_shrinks() -> None:
    rho, a, t = 1.14, 0.0127, 1.28
    prev = induced_velocity_hover(t, rho, a)
    assert induced_velocity_climb(t, rho, a, 0.0) == pytest.approx(prev)
    for V in (0.5, 2.0, 13.3):
        v = induced_velocity_climb(t, rho, a, V)
        assert 2 * rho * a * (V + v) * v == pytest.approx(t)
        assert v < prev
        prev = v
    with pytest.raises(AeroError):
        induced_velocity_climb(t, rho, a, -1.0)


def test_coaxial_pair_needs_28_percent_more_power() -> None:
    assert coaxial_power_factor() == pytest.approx(1.28, rel=0.01)
    # closed form for equal thrusts: (1 + (sqrt(17) - 1)/2) / 2
    assert coaxial_power_factor() == pytest.approx((1 + (math.sqrt(17) - 1) / 2) / 2, rel=1e-12)


def test_coaxial_solution_conserves_mass_momentum_energy() -> None:
    rho, a, t = TABLE_2_2_RHO, TABLE_2_2_DISK_AREA_M2, TABLE_2_2_THRUST_PER_ROTOR_N
    s = coaxial_hover(t, t, rho, a)
    mdot = rho * a * s.u_lower_m_s  # thesis 2.25
    mdot_u = rho * a * s.v_upper_m_s
    assert mdot * s.w_far_m_s - mdot_u * 2 * s.v_upper_m_s == pytest.approx(t)
    ke = 0.5 * mdot * s.w_far_m_s**2 - 0.5 * mdot_u * (2 * s.v_upper_m_s) ** 2
    assert ke == pytest.approx(s.power_lower_w)
    assert s.factor == pytest.approx(coaxial_power_factor())
    # the thesis's "7 m/s at the rotor, 14 m/s in the vena contracta"
    assert 2 * s.v_upper_m_s == pytest.approx(13.3, rel=0.01)


def test_slipstream_contracts_to_half_area_at_twice_the_speed() -> None:
    near = slipstream(T_HOVER, R, 0.0)
    v_h = induced_velocity_hover(T_HOVER, air_density(), math.pi * R * R)
    assert near.radius_m == pytest.approx(R)
    assert near.speed_m_s == pytest.approx(v_h)
    far = slipstream(T_HOVER, R, 100 * R, mixing_rate=0.0)
    assert far.speed_m_s == pytest.approx(2 * v_h, rel=1e-3)
    assert far.radius_m == pytest.approx(R / math.sqrt(2), rel=1e-3)


def test_overlap_fraction_geometry() -> None:
    assert disk_overlap_fraction(1.0, 1.0, 0.0) == pytest.approx(1.0)
    assert disk_overlap_fraction(1.0, 0.5, 0.2) == pytest.approx(0.25)
    assert disk_overlap_fraction(1.0, 1.0, 2.0) == 0.0
    # equal circles one radius apart: (2/pi)(acos(1/2) - (1/2) sqrt(3/4))
    expected = 2 / math.pi * (math.acos(0.5) - 0.5 * math.sqrt(0.75))
    assert disk_overlap_fraction(1.0, 1.0, 1.0) == pytest.approx(expected)


def _hand_ratio(V_over_v0: float, vp_over_v0: float) -> float:
    """BEMT by hand in units of v0: K(vp - v) = 2 v (v - V), K = 2/(vp - 1)."""
    K = 2 / (vp_over_v0 - 1)
    b = K - 2 * V_over_v0
    v = (-b + math.sqrt(b * b + 8 * K * vp_over_v0)) / 4
    assert K * (vp_over_v0 - v) == pytest.approx(2 * v * (v - V_over_v0))
    return (vp_over_v0 - v) / (vp_over_v0 - 1)


def _vp_over_v0() -> float:
    v0 = induced_velocity_hover(T_HOVER, air_density(), HORC_PROP.area_m2)
    return HORC_PROP.pitch_speed(math.sqrt(T_HOVER / KT)) / v0


def test_factor_on_axis_at_zero_separation_is_the_climb_case() -> None:
    # h = 0: the upper's slipstream is the whole disk at v_u = v0 (equal thrusts): climb at V = v0
    f = wake_thrust_factor(0.0, 0.0, T_HOVER, T_HOVER, KT)
    assert f == pytest.approx(_hand_ratio(1.0, _vp_over_v0()), rel=1e-9)
    assert 0.0 < f < 1.0


def test_factor_fully_contracted_is_the_thesis_picture() -> None:
    # no mixing, far below: inner half at 2 v_u (climb), outer half clean
    f = wake_thrust_factor(50 * R, 0.0, T_HOVER, T_HOVER, KT, mixing_rate=0.0)
    assert f == pytest.approx(0.5 + 0.5 * _hand_ratio(2.0, _vp_over_v0()), rel=1e-3)


def test_factor_is_one_when_laterally_clear_or_far() -> None:
    assert wake_thrust_factor(0.15, 2.5 * R, T_HOVER, T_HOVER, KT) == 1.0
    assert wake_thrust_factor(200.0, 0.0, T_HOVER, T_HOVER, KT) > 0.995
    assert wake_thrust_factor(-2.0, 0.0, T_HOVER, T_HOVER, KT) > 0.995
    assert wake_thrust_factor(0.15, 0.0, 0.0, T_HOVER, KT) == 1.0


def test_factor_is_monotone_in_lateral_offset_and_far_distance() -> None:
    lat = [wake_thrust_factor(0.15, d * R / 20, T_HOVER, T_HOVER, KT) for d in range(60)]
    assert all(b >= a - 1e-12 for a, b in itertools.pairwise(lat))
    far = [wake_thrust_factor(0.5 + 0.25 * k, 0.0, T_HOVER, T_HOVER, KT) for k in range(40)]
    assert all(b > a for a, b in itertools.pairwise(far))
    above = [wake_thrust_factor(-0.05 * k, 0.0, T_HOVER, T_HOVER, KT) for k in range(40)]
    assert all(b > a for a, b in itertools.pairwise(above))
    assert all(0.0 <= f <= 1.0 for f in lat + far + above)


def test_factor_is_continuous() -> None:
    for h in (0.0, 0.15):
        a = wake_thrust_factor(h - 1e-7, 0.03, T_HOVER, T_HOVER, KT)
        b = wake_thrust_factor(h + 1e-7, 0.03, T_HOVER, T_HOVER, KT)
        assert abs(a - b) < 1e-5
    edge = slipstream(T_HOVER, R, 0.15).radius_m + R
    a = wake_thrust_factor(0.15, edge - 1e-7, T_HOVER, T_HOVER, KT)
    assert a == pytest.approx(1.0, abs=1e-6)


def test_factor_depends_on_rotor_speed_only_through_inflow_over_omega() -> None:
    base = fixed_speed_thrust_ratio(10.0, 6.0, 14.0)
    assert fixed_speed_thrust_ratio(20.0, 12.0, 28.0) == pytest.approx(base)


def test_stack_factors_symmetric_for_plus_layout_at_45_degrees() -> None:
    arm = 0.125
    up = [(arm, 0, 0.15), (0, arm, 0.15), (-arm, 0, 0.15), (0, -arm, 0.15)]
    c = arm / math.sqrt(2)
    low = [(c, c, 0.0), (-c, c, 0.0), (-c, -c, 0.0), (c, -c, 0.0)]
    f = wake_thrust_factors(up, [T_HOVER] * 4, low, [T_HOVER] * 4, KT)
    assert max(f) - min(f) < 1e-12
    aligned = wake_thrust_factors(
        up, [T_HOVER] * 4, [(x, y, 0.0) for x, y, _ in up], [T_HOVER] * 4, KT
    )
    assert f[0] > aligned[0]  # rotating the lower by 45° moves its disks partly out of the wakes
