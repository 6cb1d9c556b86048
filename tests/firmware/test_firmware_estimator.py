"""The firmware's attitude estimator (C core, no twin: the twin's IMU model hands out angles,
as a DMP would) against synthetic MPU-6000 words built from known attitudes and rates."""

from __future__ import annotations

import math

import numpy as np
import pytest
import qlcore

LSB_PER_G = 4096.0
LSB_PER_RAD_S = 16.4 * 180.0 / math.pi
DT = 0.005
DEG = math.pi / 180.0


def raw_words(roll: float, pitch: float, rates_frd: tuple[float, float, float] = (0, 0, 0),
              accel_scale: float = 1.0) -> list[int]:  # fmt: skip
    """Sensor-frame words (ax ay az temp gx gy gz) of a still IMU at (roll, pitch), FRD.

    Specific force in FRD at rest: g (sin θ, −sin φ cos θ, −cos φ cos θ). The APM 2.x
    mounting: FRD x = sensor y, y = sensor x, z = −sensor z.
    """
    f = np.array(
        [math.sin(pitch), -math.sin(roll) * math.cos(pitch), -math.cos(roll) * math.cos(pitch)]
    )
    f *= LSB_PER_G * accel_scale
    w = np.array(rates_frd) * LSB_PER_RAD_S
    return [round(f[1]), round(f[0]), round(-f[2]), 0, round(w[1]), round(w[0]), round(-w[2])]


def test_a_still_tilted_imu_reads_its_tilt_at_once() -> None:
    for roll, pitch in (
        (10 * DEG, -5 * DEG),
        (-35 * DEG, 20 * DEG),
        (170 * DEG, 0.0),
        (0.0, 80 * DEG),
    ):
        est = qlcore.Estimator()
        out = est.update(raw_words(roll, pitch), DT)
        assert out[0] == pytest.approx(roll, abs=0.02 * DEG)
        assert out[1] == pytest.approx(pitch, abs=0.02 * DEG)
        # the sines and cosines handed to the autopilot are those of the angles
        sr, cr, sp, cp = out[6:10]
        assert (sr, cr, sp, cp) == pytest.approx(
            (math.sin(out[0]), math.cos(out[0]), math.sin(out[1]), math.cos(out[1])), abs=2e-5
        )


def test_the_axis_mapping_follows_the_apm2_mounting() -> None:
    est = qlcore.Estimator()
    out = est.update([0, 0, 4096, 0, 164, -328, 492], DT)  # level; sensor gyro x, y, z
    p, q, r = out[3:6]
    k = 10.0 * DEG  # 164 LSB = 10 deg/s
    assert (p, q, r) == pytest.approx((-2 * k, k, -3 * k), rel=1e-5)  # p = gy, q = gx, r = -gz


def test_gyros_alone_integrate_the_attitude() -> None:
    est = qlcore.Estimator()
    est.update(raw_words(0.0, 0.0), DT)
    for _ in range(100):  # 0.5 s at 1 rad/s of roll; accelerometer reads 0 g (gated off)
        out = est.update(raw_words(0.0, 0.0, (1.0, 0.0, 0.0), accel_scale=0.0), DT)
    assert out[0] == pytest.approx(0.5, abs=2e-3)
    assert out[1] == pytest.approx(0.0, abs=1e-4)


def test_the_accelerometer_bounds_a_gyro_bias_at_bias_times_tau() -> None:
    tau, bias = 1.0, 0.01
    est = qlcore.Estimator(tau)
    for _ in range(int(10 * tau / DT)):
        out = est.update(raw_words(0.0, 0.0, (bias, 0.0, 0.0)), DT)
    assert out[0] == pytest.approx(bias * tau, rel=0.1)


def test_it_tracks_a_slow_rotation_with_consistent_sensors() -> None:
    est = qlcore.Estimator()
    worst = 0.0
    for k in range(1000):
        t = k * DT
        roll, rate = 0.4 * math.sin(t), 0.4 * math.cos(t)
        out = est.update(raw_words(roll, 0.0, (rate, 0.0, 0.0)), DT)
        worst = max(worst, abs(out[0] - roll))
    assert worst < 0.2 * DEG


def test_yaw_integrates_the_z_gyro_until_switched_off() -> None:
    est = qlcore.Estimator()
    for _ in range(200):
        out = est.update(raw_words(0.0, 0.0, (0.0, 0.0, 0.2)), DT)
    assert out[2] == pytest.approx(0.2 * 200 * DT, rel=1e-3)
    est.integrate_yaw(False)
    held = out[2]
    for _ in range(50):
        out = est.update(raw_words(0.0, 0.0, (0.0, 0.0, 0.2)), DT)
    assert out[2] == held


def test_the_polynomial_atan2_is_within_2e_5_rad_everywhere() -> None:
    rng = np.random.default_rng(3)
    worst = 0.0
    for roll in rng.uniform(-math.pi, math.pi, 400):
        pitch = float(rng.uniform(-1.4, 1.4))
        out = qlcore.Estimator().update(raw_words(float(roll), pitch), DT)
        # compare with atan2 of the same quantised words, so only the approximation is measured
        w = raw_words(float(roll), pitch)
        fx, fy, fz = w[1], w[0], -w[2]
        worst = max(
            worst,
            abs(out[0] - math.atan2(-fy, -fz)),
            abs(out[1] - math.atan2(fx, math.hypot(fy, fz))),
        )
    assert worst < 2e-5


def thrust_words(rates_frd: tuple[float, float, float] = (0, 0, 0)) -> list[int]:
    """A multirotor's accelerometer in flight: the thrust's specific force (1 g here) along
    body -z whatever the tilt, as firmware_emu/hil/imu.py makes it from the world."""
    return raw_words(0.0, 0.0, rates_frd)


def _bank(est: qlcore.Estimator, roll: float, steps: int = 100) -> tuple[float, ...]:
    """Roll to ``roll`` in ``steps`` samples, the accelerometer reading thrust only."""
    rate = roll / (steps * DT)
    out: tuple[float, ...] = ()
    for _ in range(steps):
        out = est.update(thrust_words((rate, 0.0, 0.0)), DT)
    return out


def test_in_flight_a_held_bank_is_not_pulled_towards_level_by_the_thrust() -> None:
    # The finding of the ELF under simavr: on the ground (tau 1 s) the thrust's specific force
    # pulls a held 10 deg bank towards level (telemetry 0.8 x truth in point-to-point legs).
    roll = 10 * DEG
    ground, flight = qlcore.Estimator(1.0), qlcore.Estimator(1.0)
    for est in (ground, flight):
        est.update(raw_words(0.0, 0.0), DT)
    flight.set_flight(True)
    _bank(ground, roll), _bank(flight, roll)
    for _ in range(400):  # hold the bank for 2 s
        g_out = ground.update(thrust_words(), DT)
        f_out = flight.update(thrust_words(), DT)
    assert g_out[0] < 0.3 * roll  # the ground filter has mostly levelled a real bank
    assert f_out[0] == pytest.approx(roll, abs=0.05 * DEG)


def test_in_flight_the_calibrated_gyro_bias_is_subtracted() -> None:
    # rad/s, the IMU model's range, whole LSBs (the calibration's mean of noisy words resolves
    # sub-LSB biases; a noiseless word cannot)
    bias = tuple(n / LSB_PER_RAD_S for n in (9, -7, 4))
    est = qlcore.Estimator(1.0)
    est.update(raw_words(0.0, 0.0, bias), DT)
    est.set_flight(True, bias)
    for _ in range(2000):  # 10 s still, gyros reading only their bias
        out = est.update(raw_words(0.0, 0.0, bias), DT)
    assert abs(out[0]) < 0.01 * DEG and abs(out[1]) < 0.01 * DEG
    drifting = qlcore.Estimator(1.0)
    drifting.update(raw_words(0.0, 0.0, bias), DT)
    drifting.set_flight(True)  # no bias given: gyro-only integrates it (0.1 rad in 10 s)
    for _ in range(2000):
        out = drifting.update(raw_words(0.0, 0.0, bias), DT)
    assert out[0] == pytest.approx(bias[0] * 10.0, rel=0.05)


def test_on_landing_the_accelerometer_levels_it_again_with_tau() -> None:
    est = qlcore.Estimator(1.0)
    est.update(raw_words(0.0, 0.0), DT)
    est.set_flight(True)
    for _ in range(400):  # 2 s of a 0.01 rad/s drift in flight (bias not given)
        out = est.update(thrust_words((0.01, 0.0, 0.0)), DT)
    assert out[0] == pytest.approx(0.02, rel=0.05)
    est.set_flight(False)
    for _ in range(200):  # 1 s = tau on the ground, still and level
        out = est.update(raw_words(0.0, 0.0), DT)
    assert out[0] == pytest.approx(0.02 * math.exp(-1.0), rel=0.05)


def test_in_flight_an_optional_slow_correction_still_levels_over_its_tau() -> None:
    est = qlcore.Estimator(1.0, tau_flight_s=20.0)
    est.update(raw_words(0.0, 0.0), DT)
    est.set_flight(True)
    _bank(est, 10 * DEG)
    for _ in range(int(20.0 / DT)):  # one tau_flight of a held bank
        out = est.update(thrust_words(), DT)
    assert out[0] == pytest.approx(10 * DEG * math.exp(-1.0), rel=0.05)


def test_in_flight_the_bias_is_the_mean_of_the_still_samples_before_arming() -> None:
    # The calibration's window is 1 s (200 samples: 3.5e-4 rad/s left of the noise, 1.2 deg a
    # minute of drift on the flight ELF); the estimator averages every still sample since boot.
    rng = np.random.default_rng(3)
    bias = np.array([-0.0077, -0.0021, 0.0003])  # rad/s, FRD (the IMU model's seed 3)
    noise = 0.005  # rad/s rms per axis, the IMU model's

    def noisy() -> list[int]:
        return raw_words(0.0, 0.0, tuple(bias + rng.normal(0.0, noise, 3)))

    est = qlcore.Estimator(1.0)
    for k in range(8000):  # 40 s on the ground, still; one shake of the table (excluded)
        rates = (0.5, 0.0, 0.0) if 3000 <= k < 3100 else (0.0, 0.0, 0.0)
        w = raw_words(0.0, 0.0, tuple(bias + np.array(rates) + rng.normal(0.0, noise, 3)))
        est.update(w if rates[0] else noisy(), DT)
    out = est.update(noisy(), DT)
    r0, p0 = out[0], out[1]
    est.set_flight(True, (0.0, 0.0, 0.0))  # a useless calibration: the still mean wins
    for _ in range(12000):  # 60 s
        out = est.update(noisy(), DT)
    # residual ~ noise / sqrt(7,900) = 5.6e-5 rad/s: 3.4 mrad in 60 s at one sigma
    assert abs(out[0] - r0) < 0.012 and abs(out[1] - p0) < 0.012
