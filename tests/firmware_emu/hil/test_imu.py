"""The MPU-6000 measurement model (firmware_emu/hil/imu.py): analytic cases in the sensor frame
and the C estimator (qlcore) recovering the truth's attitude from the raw words."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.hil.imu import (
    MpuModel,
    frd_to_sensor,
    raw_words,
    sensor_to_frd,
    specific_force_frd,
)
from firmware_emu.physics.imu import Imu, ImuParams
from firmware_emu.physics.vehicles import G

ZERO = (0.0, 0.0, 0.0)


def _state(phi: float = 0.0, theta: float = 0.0, psi: float = 0.0,
           rates: tuple[float, float, float] = ZERO) -> np.ndarray:  # fmt: skip
    y = np.zeros(16)
    y[6:9] = (phi, theta, psi)
    y[9:12] = rates
    return y


def _ideal(t_boot: float = 0.0) -> MpuModel:
    return MpuModel(Imu(ImuParams.ideal(), np.random.default_rng(0), t_boot))


def test_frame_mapping_is_the_apm2_one_and_an_involution() -> None:
    # FRD x = sensor y, FRD y = sensor x, FRD z = -sensor z (firmware/core/estimator.h)
    assert frd_to_sensor((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert sensor_to_frd(frd_to_sensor((0.1, -0.2, 0.3))) == pytest.approx((0.1, -0.2, 0.3))


def test_level_hover_reads_minus_g_in_frd_plus_g_on_sensor_z() -> None:
    for psi in (0.0, 1.0, -2.5):  # yaw does not matter
        f = specific_force_frd(_state(psi=psi), ZERO)
        assert f == pytest.approx((0.0, 0.0, -G), abs=1e-12)
    m = _ideal().measure(0.0, _state(), ZERO)
    assert m.accel_mps2 == pytest.approx((0.0, 0.0, G), abs=1e-12)
    assert m.gyro_rad_s == pytest.approx(ZERO, abs=1e-12)
    raw = raw_words(m)
    assert raw[:3] == (0, 0, 4096)  # ±8 g: 4096 LSB/g on +z of the sensor
    assert raw[3] == round((30.0 - 36.53) * 340.0)


def test_free_fall_reads_nothing_and_a_climb_reads_more_than_g() -> None:
    assert specific_force_frd(_state(), (0.0, 0.0, -G)) == pytest.approx(ZERO, abs=1e-12)
    assert specific_force_frd(_state(), (0.0, 0.0, 2.0))[2] == pytest.approx(-(G + 2.0))


def test_roll_10_deg_right_wing_down() -> None:
    phi = math.radians(10.0)  # FLU roll +: right side (−y) goes down; FRD roll = φ
    f = specific_force_frd(_state(phi=phi), ZERO)
    # the gravity direction "down" is -f/g = (0, sin φ, cos φ) in FRD
    assert f == pytest.approx((0.0, -G * math.sin(phi), -G * math.cos(phi)), abs=1e-12)
    m = _ideal().measure(0.0, _state(phi=phi), ZERO)
    assert m.accel_mps2 == pytest.approx((-G * math.sin(phi), 0.0, G * math.cos(phi)), abs=1e-12)


def test_pitch_10_deg_nose_down() -> None:
    theta = math.radians(10.0)  # FLU θ > 0 about y-left: nose down; FRD pitch = −θ < 0
    f = specific_force_frd(_state(theta=theta), ZERO)
    # gravity leans forward, the reaction the accelerometer reads points back:
    # -f/g = (-sin(FRD pitch), 0, cos(FRD pitch)) = (sin θ, 0, cos θ)
    assert f == pytest.approx((-G * math.sin(theta), 0.0, -G * math.cos(theta)), abs=1e-12)


def test_constant_yaw_rate_and_body_rates_map_to_sensor_axes() -> None:
    m = _ideal().measure(0.0, _state(rates=(0.0, 0.0, 0.5)), ZERO)  # FLU r = +0.5 (yaw left)
    assert m.gyro_rad_s == pytest.approx((0.0, 0.0, 0.5))  # FRD r = -0.5 → sensor z = +0.5
    m = _ideal().measure(0.0, _state(rates=(0.1, 0.2, 0.0)), ZERO)
    assert m.gyro_rad_s == pytest.approx((-0.2, 0.1, 0.0))  # FRD (0.1, -0.2, 0) → (y, x, -z)
    raw = raw_words(_ideal().measure(0.0, _state(rates=(0.0, 0.0, 1.0)), ZERO))
    assert raw[6] == round(math.degrees(1.0) * 16.4)


def test_the_model_draws_the_twins_errors_in_the_twins_order() -> None:
    pr = ImuParams()
    twin, mpu = Imu(pr, np.random.default_rng(7)), MpuModel(Imu(pr, np.random.default_rng(7)))
    for k in range(300):
        y = _state(0.05, -0.02, 0.3, (0.01, 0.02, 0.03))
        s, m = twin.sample(k * 0.005, y), mpu.measure(k * 0.005, y, ZERO)
        assert m.imu == s
        assert sensor_to_frd(m.gyro_rad_s) == pytest.approx((s.p, s.q, s.r), abs=1e-15)
        v = -np.asarray(sensor_to_frd(m.accel_mps2)) / G  # down, FRD
        assert math.atan2(v[1], v[2]) == pytest.approx(s.roll, abs=1e-12)
        assert math.atan2(-v[0], math.hypot(v[1], v[2])) == pytest.approx(s.pitch, abs=1e-12)


def _estimate(mpu: MpuModel, y: np.ndarray, n: int = 2000, dt: float = 0.005) -> tuple[float, ...]:
    from qlcore import Estimator

    est = Estimator(tau_s=1.0)
    out: tuple[float, ...] = ()
    for k in range(n):
        out = est.update(raw_words(mpu.measure(k * dt, y, ZERO)), dt)
    return out


@pytest.mark.parametrize(
    ("phi_deg", "theta_deg"), [(0.0, 0.0), (10.0, 0.0), (0.0, -10.0), (7.0, 12.0), (-20.0, 5.0)]
)
def test_c_estimator_recovers_truth_from_the_raw_words(phi_deg: float, theta_deg: float) -> None:
    phi, theta = math.radians(phi_deg), math.radians(theta_deg)
    roll, pitch, *_ = _estimate(_ideal(), _state(phi, theta, 0.4))
    assert math.degrees(roll) == pytest.approx(phi_deg, abs=0.5)
    assert math.degrees(pitch) == pytest.approx(-theta_deg, abs=0.5)  # FRD pitch = −θ


def test_c_estimator_sees_the_twins_settled_bias_with_the_real_model() -> None:
    imu = Imu(ImuParams(), np.random.default_rng(3))
    phi, theta = math.radians(4.0), math.radians(-3.0)
    # 45 s: the bias has settled (T_s ≤ 40 s); the filter (τ = 1 s) averages the noise
    roll, pitch, *_ = _estimate(MpuModel(imu), _state(phi, theta), n=9000)
    b_roll, b_pitch = imu.final_bias
    assert math.degrees(roll) == pytest.approx(math.degrees(phi + b_roll), abs=0.5)
    assert math.degrees(pitch) == pytest.approx(math.degrees(-theta + b_pitch), abs=0.5)


def test_c_estimator_rates_match_with_a_constant_yaw_rate() -> None:
    est = _estimate(_ideal(), _state(rates=(0.0, 0.0, 0.5)), n=200)
    p, q, r = est[3:6]
    assert (p, q) == pytest.approx((0.0, 0.0), abs=2e-3)
    assert r == pytest.approx(-0.5, abs=2e-3)  # FRD r = −FLU r (16.4 LSB/(°/s) quantisation)
