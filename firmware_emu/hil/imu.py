"""What the APM 2.6's MPU-6000 measures, from the world's truth. Pure.

The twin's IMU model (`firmware_emu.physics.imu.Imu`) hands out attitude angles; the real chip
hands out specific force and body rates. This module turns one into the other without a second
error model: every step it draws the twin's sample (same parameters, same seeded generator,
same draws in the same order, so a seed gives the twin and the ELF the same sensor errors and
the world the same random stream) and builds the raw measurement around it:

- **gyro**: the sample's rates (truth ``(p, −q, −r)`` in FRD plus the constant bias and white
  noise of the model), mapped to the sensor frame.
- **accelerometer**: the specific force ``f = Rᵀ(a − g)`` (``a`` the inertial acceleration,
  ``g = (0, 0, −9.81)`` in the z-up world; level hover: ``f = (0, 0, +g)`` in the body FLU frame,
  ``(0, 0, −g)`` in FRD) rotated by the model's roll/pitch error: with ``B(r, p) = Rx(r)ᵀ Ry(p)ᵀ``
  (the FRD gravity direction of roll ``r`` and pitch ``p`` is ``B(r, p) e₃``), the accelerometer
  reads ``B(r_m, p_m) B(r, p)ᵀ f``, ``(r, p)`` the truth's FRD roll/pitch ``(φ, −θ)`` and
  ``(r_m, p_m)`` the sample's. At rest an estimator that takes the gravity direction from the
  accelerometer therefore sees exactly the twin's biased, noisy, settling angles; in
  accelerated flight it sees the acceleration too, as a real accelerometer does.
- frames: the world is z up, the body FLU with Z-Y-X Euler angles (`physics.rotations`); FRD =
  diag(1, −1, −1) FLU (THESIS-NOTES eq. 4.5); the APM 2.x mounts the MPU-6000 so that FRD
  x = sensor y, y = sensor x, z = −sensor z (ArduPilot's APM2 mapping, firmware/core/estimator.h),
  an involution, so sensor x = FRD y, sensor y = FRD x, sensor z = −FRD z. Level on the ground
  the sensor reads ``(0, 0, +g)``.

``raw_words`` quantises a measurement as the chip's registers would at given full scales
(±8 g: 4096 LSB/g, ±2000 °/s: 16.4 LSB/(°/s), temperature ``raw/340 + 36.53 °C``), for tests
and for a chip driven with raw words.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from firmware_emu.physics.imu import Imu, ImuSample
from firmware_emu.physics.rotations import rotation_zyx
from firmware_emu.physics.vehicles import G

Vec3 = tuple[float, float, float]

ACCEL_LSB_PER_G_8G = 4096.0  # MPU-6000 datasheet, AFS_SEL = 2 (±8 g)
GYRO_LSB_PER_DPS_2000 = 16.4  # FS_SEL = 3 (±2000 °/s)
TEMP_LSB_PER_C = 340.0
TEMP_OFFSET_C = 36.53
BOARD_TEMP_C = 30.0  # what the die reads on a warm board [°C]


def frd_to_sensor(v: Sequence[float]) -> Vec3:
    """An FRD vector in the APM 2.6's MPU-6000 axes (sensor x = FRD y, y = FRD x, z = −FRD z)."""
    return (float(v[1]), float(v[0]), -float(v[2]))


def sensor_to_frd(v: Sequence[float]) -> Vec3:
    """The inverse mapping (the same permutation: it is an involution)."""
    return (float(v[1]), float(v[0]), -float(v[2]))


def specific_force_frd(state: np.ndarray, accel_world: npt.ArrayLike) -> Vec3:
    """``f = Rᵀ(a − g)`` in FRD [m/s²], ``state`` the 12-state truth (angles at 6..8)."""
    R = rotation_zyx(float(state[6]), float(state[7]), float(state[8]))
    a = np.asarray(accel_world, dtype=float)
    fw = np.array([a[0], a[1], a[2] + G])
    fb = R.T @ fw  # body FLU
    return (float(fb[0]), -float(fb[1]), -float(fb[2]))


def _gravity_frame(roll: float, pitch: float) -> np.ndarray:
    """``B(r, p) = Rx(r)ᵀ Ry(p)ᵀ``: level FRD axes → body FRD axes, no yaw."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    rx_t = np.array([[1.0, 0.0, 0.0], [0.0, cr, sr], [0.0, -sr, cr]])
    ry_t = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
    return rx_t @ ry_t


def attitude_error(true_rp: Sequence[float], measured_rp: Sequence[float]) -> np.ndarray:
    """The rotation that takes the gravity direction of ``true_rp`` to that of ``measured_rp``
    (FRD roll, pitch [rad]): ``B(measured) B(true)ᵀ``."""
    return _gravity_frame(measured_rp[0], measured_rp[1]) @ _gravity_frame(true_rp[0], true_rp[1]).T


@dataclass(frozen=True)
class MpuMeasurement:
    """One MPU-6000 reading in its own (sensor) axes, SI."""

    t: float  # [s]
    accel_mps2: Vec3  # specific force, sensor frame [m/s²]
    gyro_rad_s: Vec3  # body rates, sensor frame [rad/s]
    temp_c: float  # die temperature [°C]
    imu: ImuSample  # the twin-frame sample whose errors it carries (logs, comparisons)


def _int16(x: float) -> int:
    return max(-32768, min(32767, round(x)))


def raw_words(
    m: MpuMeasurement,
    accel_lsb_per_g: float = ACCEL_LSB_PER_G_8G,
    gyro_lsb_per_dps: float = GYRO_LSB_PER_DPS_2000,
) -> tuple[int, int, int, int, int, int, int]:
    """(ax, ay, az, temp, gx, gy, gz) as the chip's registers from ACCEL_XOUT_H on (int16,
    saturating), at the given full scales."""
    ka = accel_lsb_per_g / G
    kg = gyro_lsb_per_dps * 180.0 / math.pi
    a, w = m.accel_mps2, m.gyro_rad_s
    temp = (m.temp_c - TEMP_OFFSET_C) * TEMP_LSB_PER_C
    return (
        _int16(a[0] * ka),
        _int16(a[1] * ka),
        _int16(a[2] * ka),
        _int16(temp),
        _int16(w[0] * kg),
        _int16(w[1] * kg),
        _int16(w[2] * kg),
    )


class MpuModel:
    """The MPU-6000 of one vehicle, around that vehicle's twin `Imu` (its errors and draws)."""

    def __init__(self, imu: Imu, temp_c: float = BOARD_TEMP_C) -> None:
        self.imu = imu
        self.temp_c = temp_c

    def measure(self, t: float, state: np.ndarray, accel_world: npt.ArrayLike) -> MpuMeasurement:
        """The reading at ``t`` [s] for the truth ``state`` and inertial acceleration
        ``accel_world`` [m/s², z up]; call with ``t`` increasing (one draw of the IMU model)."""
        s = self.imu.sample(t, state)
        f = specific_force_frd(state, accel_world)
        true_rp = (float(state[6]), -float(state[7]))
        fm = attitude_error(true_rp, (s.roll, s.pitch)) @ np.asarray(f)
        return MpuMeasurement(
            t=t,
            accel_mps2=frd_to_sensor(fm),
            gyro_rad_s=frd_to_sensor((s.p, s.q, s.r)),
            temp_c=self.temp_c,
            imu=s,
        )
