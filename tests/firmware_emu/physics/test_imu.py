"""IMU model: per-boot bias and settling (THESIS-NOTES §6), noise, gyro yaw drift, frame signs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.physics.imu import Imu, ImuParams

DEG = math.pi / 180.0
DT = 1.0 / 200.0


def truth(phi: float = 0.0, theta: float = 0.0, psi: float = 0.0, p=0.0, q=0.0, r=0.0):
    s = np.zeros(16)
    s[6:12] = (phi, theta, psi, p, q, r)
    s[12:] = 1000.0  # motor speeds: must be ignored
    return s


def test_bias_magnitudes_within_range_with_both_signs_over_many_seeds() -> None:
    finals = np.array([Imu(ImuParams(), np.random.default_rng(s)).final_bias for s in range(400)])
    mags = np.abs(finals)
    assert mags.min() >= 0.5 * DEG
    assert mags.max() <= 5.0 * DEG
    # Spread over the range, not stuck at one end.
    assert mags.min() < 0.7 * DEG and mags.max() > 4.8 * DEG
    for axis in (0, 1):
        frac_pos = np.mean(finals[:, axis] > 0)
        assert 0.4 < frac_pos < 0.6
    # Roll and pitch biases are drawn independently.
    assert abs(np.corrcoef(finals[:, 0], finals[:, 1])[0, 1]) < 0.2


def test_bias_starts_elsewhere_and_settles_within_one_percent_by_40_s() -> None:
    for seed in range(200):
        imu = Imu(ImuParams(), np.random.default_rng(seed), t_boot=3.0)
        final = np.array(imu.final_bias)
        start = np.array(imu.initial_bias)
        transient = np.abs(start - final)
        assert np.all(transient >= 1.0 * DEG - 1e-12)
        assert np.allclose(imu.bias_at(3.0), start)
        assert np.allclose(imu.bias_at(0.0), start)  # before boot: the power-up value
        at_5 = np.abs(np.array(imu.bias_at(3.0 + 5.0)) - final)
        at_40 = np.abs(np.array(imu.bias_at(3.0 + 40.0)) - final)
        assert np.all(at_5 > 0.4 * transient)  # far from settled 5 s after power-up
        assert np.all(at_40 <= 0.01 * transient + 1e-15)
        assert np.all(at_40 < 0.03 * DEG)  # below the angle noise
        assert 30.0 <= imu.settle_time_s <= 40.0
        at_30 = np.abs(np.array(imu.bias_at(3.0 + 30.0)) - final)
        assert np.all(at_30 >= 0.01 * transient - 1e-15)  # not settled before 30 s


def test_angle_and_gyro_noise_statistics_after_settling() -> None:
    params = ImuParams()
    imu = Imu(params, np.random.default_rng(7))
    n = 20000
    samples = [imu.sample(100.0 + k * DT, truth()) for k in range(n)]
    roll = np.array([s.roll for s in samples]) - imu.final_bias[0]
    pitch = np.array([s.pitch for s in samples]) - imu.final_bias[1]
    gyro = np.array([(s.p, s.q, s.r) for s in samples]) - np.array(imu.gyro_bias)
    for err, sigma in ((roll, params.angle_noise_rad), (pitch, params.angle_noise_rad)):
        assert abs(err.mean()) < 4 * sigma / math.sqrt(n)
        assert err.std() == pytest.approx(sigma, rel=0.03)
    assert np.all(np.abs(gyro.mean(axis=0)) < 4 * params.gyro_noise_rad_s / math.sqrt(n))
    assert np.allclose(gyro.std(axis=0), params.gyro_noise_rad_s, rtol=0.03)
    # Noise is white: no lag-1 correlation.
    assert abs(np.corrcoef(roll[:-1], roll[1:])[0, 1]) < 0.05


def test_gyro_biases_are_constant_and_within_limit() -> None:
    biases = np.array([Imu(ImuParams(), np.random.default_rng(s)).gyro_bias for s in range(300)])
    assert np.abs(biases).max() <= 0.01
    assert np.abs(biases).max() > 0.009


@pytest.mark.slow  # 20 IMUs over 60 s at 200 Hz
def test_yaw_drifts_from_gyro_bias_and_grows_with_time() -> None:
    drift_10, drift_60 = [], []
    for seed in range(20):
        imu = Imu(ImuParams(), np.random.default_rng(seed))
        t0 = 100.0  # after settling, so the angle bias (which tilts the yaw rate) is constant
        yaw0 = imu.sample(t0, truth(psi=0.3)).yaw
        assert yaw0 == pytest.approx(-0.3, abs=1e-12)  # starts at the true yaw (IMU frame)
        d10 = d60 = 0.0
        for k in range(1, int(60.0 / DT) + 1):
            s = imu.sample(t0 + k * DT, truth(psi=0.3))
            if k == int(10.0 / DT):
                d10 = s.yaw - yaw0
        d60 = s.yaw - yaw0
        # Drift is the gyro bias seen through the biased attitude, (sφ q_b + cφ r_b)/cθ, times t;
        # white gyro noise adds a random walk of σ·dt·√N ≈ 0.003 rad.
        (b_roll, b_pitch), (_, q_b, r_b) = imu.final_bias, imu.gyro_bias
        rate = (math.sin(b_roll) * q_b + math.cos(b_roll) * r_b) / math.cos(b_pitch)
        assert d60 == pytest.approx(rate * 60.0, abs=0.012)
        drift_10.append(abs(d10))
        drift_60.append(abs(d60))
    assert np.mean(drift_60) > 4.0 * np.mean(drift_10)
    assert np.mean(drift_60) > 0.1  # ~0.3 rad mean for biases uniform in ±0.01 rad/s


def test_ideal_imu_reports_truth_in_frd_frame() -> None:
    imu = Imu(ImuParams.ideal(), np.random.default_rng(0))
    s = imu.sample(0.0, truth(0.1, 0.2, 0.3, 0.4, 0.5, 0.6))
    assert (s.roll, s.pitch, s.yaw) == pytest.approx((0.1, -0.2, -0.3))
    assert (s.p, s.q, s.r) == pytest.approx((0.4, -0.5, -0.6))
    assert imu.bias_at(0.0) == (0.0, 0.0)
    assert imu.gyro_bias == (0.0, 0.0, 0.0)


def test_ideal_imu_integrates_yaw_rate_with_frd_sign() -> None:
    imu = Imu(ImuParams.ideal(), np.random.default_rng(0))
    r_body = 0.5  # rad/s, counter-clockwise seen from above (FLU) → IMU yaw decreases
    for k in range(201):
        t = k * DT
        s = imu.sample(t, truth(psi=r_body * t, r=r_body))
    assert s.yaw == pytest.approx(-r_body * 1.0, abs=1e-9)


def test_ideal_imu_yaw_uses_euler_rate_when_tilted() -> None:
    # Rolled 30° and turning about inertial z at ψ̇: body rates q = sφ cθ ψ̇, r = cφ cθ ψ̇.
    phi, psidot = 30 * DEG, 0.4
    imu = Imu(ImuParams.ideal(), np.random.default_rng(0))
    for k in range(201):
        t = k * DT
        s = imu.sample(
            t, truth(phi=phi, psi=psidot * t, q=math.sin(phi) * psidot, r=math.cos(phi) * psidot)
        )
    assert s.yaw == pytest.approx(-psidot, abs=1e-9)


def test_same_seed_same_readings_and_time_must_not_go_back() -> None:
    a = Imu(ImuParams(), np.random.default_rng(42))
    b = Imu(ImuParams(), np.random.default_rng(42))
    for k in range(10):
        assert a.sample(k * DT, truth()) == b.sample(k * DT, truth())
    with pytest.raises(ValueError, match="before the previous sample"):
        a.sample(0.0, truth())
