"""IMU model of the APM 2.6's MPU-6000 (THESIS-NOTES §6, eqs. 4.6–4.8): bias, noise, settling.

Pure: time ``t`` [s] is an argument and randomness comes from an injected
``numpy.random.Generator``. Output is in the IMU frame FRD = diag(1, −1, −1) of the body
FLU frame (THESIS-NOTES eq. 4.5): roll = φ, pitch = −θ, yaw = −ψ, gyro = (p, −q, −r).

Truth state layout (``firmware_emu.physics.dynamics``; indices used directly so this module does not
depend on the physics): ``[x, y, z, vx, vy, vz, φ, θ, ψ, p, q, r, …]``; entries past 12 ignored.

Model, per boot:

- roll/pitch bias ``η(t) = η_f + (η_0 − η_f) exp(−(t − t_boot)/τ)``: the final bias ``η_f`` has
  a magnitude uniform in [0.5°, 5°] and a random sign per axis; the start value differs from it
  by 1°–3° (random sign); ``τ = T_s / ln(1/settle_fraction)`` with the settling time ``T_s``
  uniform in [30, 40] s, i.e. at ``T_s`` the transient has decayed to 1 % of its initial size.
- white noise on roll/pitch and on the three gyros; a constant gyro bias per axis.
- yaw (no magnetometer): starts at the true yaw at the first sample and integrates the
  Euler yaw rate computed from the measured gyros and angles, ``(sin φ q + cos φ r)/cos θ``
  (which is the z gyro at level), so the gyro bias and noise make it drift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_PHI, _THETA, _PSI, _P, _Q, _R = 6, 7, 8, 9, 10, 11


@dataclass(frozen=True)
class ImuParams:
    """IMU error model. Angles [rad], rates [rad/s], times [s]."""

    bias_min_rad: float = math.radians(0.5)  # smallest final |roll/pitch bias| [rad] (§6)
    bias_max_rad: float = math.radians(5.0)  # largest final |roll/pitch bias| [rad] (§6)
    initial_offset_min_rad: float = math.radians(1.0)  # min |η_0 − η_f| at power-up [rad]
    initial_offset_max_rad: float = math.radians(3.0)  # max |η_0 − η_f| at power-up [rad]
    settle_time_min_s: float = 30.0  # shortest settling time T_s [s] (§6)
    settle_time_max_s: float = 40.0  # longest settling time T_s [s] (§6)
    settle_fraction: float = 0.01  # transient left at T_s, relative to its initial size [-]
    angle_noise_rad: float = math.radians(0.15)  # white noise σ on roll and pitch [rad]
    gyro_noise_rad_s: float = 0.005  # white noise σ per gyro axis [rad/s]
    gyro_bias_max_rad_s: float = 0.01  # constant gyro bias, uniform in ±this per axis [rad/s]
    bias_enabled: bool = True  # False: no angle or gyro bias, no settling
    noise_enabled: bool = True  # False: no white noise

    @classmethod
    def ideal(cls) -> ImuParams:
        """An IMU that reports the truth (yaw still integrated from the gyro)."""
        return cls(bias_enabled=False, noise_enabled=False)


@dataclass(frozen=True)
class ImuSample:
    """One IMU reading in the IMU (FRD) frame."""

    t: float  # [s]
    roll: float  # [rad]
    pitch: float  # [rad]
    yaw: float  # gyro-integrated, unwrapped, drifts [rad]
    p: float  # [rad/s]
    q: float  # [rad/s]
    r: float  # [rad/s]


def _signed_uniform(rng: np.random.Generator, lo: float, hi: float, n: int) -> np.ndarray:
    """``n`` values with magnitude uniform in [lo, hi] and random sign."""
    mag = rng.uniform(lo, hi, size=n)
    sign = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    return np.asarray(mag * sign, dtype=float)


_NOISE_BLOCK = 256  # noise samples drawn per numpy call
_NO_NOISE = (0.0, 0.0, 0.0, 0.0, 0.0)


class Imu:
    """A simulated IMU; per-boot biases are drawn from ``rng`` at construction."""

    def __init__(self, params: ImuParams, rng: np.random.Generator, t_boot: float = 0.0) -> None:
        self.params = params
        self.t_boot = float(t_boot)
        self._rng = rng
        pr = params
        # Always draw, in a fixed order, so a seed gives the same noise with bias on or off.
        final = _signed_uniform(rng, pr.bias_min_rad, pr.bias_max_rad, 2)
        offset = _signed_uniform(rng, pr.initial_offset_min_rad, pr.initial_offset_max_rad, 2)
        settle = float(rng.uniform(pr.settle_time_min_s, pr.settle_time_max_s))
        gyro_bias = rng.uniform(-pr.gyro_bias_max_rad_s, pr.gyro_bias_max_rad_s, size=3)
        if not pr.bias_enabled:
            final[:] = 0.0
            offset[:] = 0.0
            gyro_bias[:] = 0.0
        self._final_bias = final
        self._initial_bias = final + offset
        self.settle_time_s = settle
        self.time_constant_s = settle / math.log(1.0 / pr.settle_fraction)
        self._gyro_bias = gyro_bias
        self._yaw: float | None = None
        self._t_last: float | None = None
        self._final_f = (float(final[0]), float(final[1]))
        self._initial_f = (float(self._initial_bias[0]), float(self._initial_bias[1]))
        self._gyro_f = (float(gyro_bias[0]), float(gyro_bias[1]), float(gyro_bias[2]))
        self._noise_buf: list[list[float]] = []  # rows of (roll, pitch, p, q, r) noise
        self._noise_i = 0

    @property
    def final_bias(self) -> tuple[float, float]:
        """Settled (roll, pitch) bias of this boot [rad]."""
        return (float(self._final_bias[0]), float(self._final_bias[1]))

    @property
    def initial_bias(self) -> tuple[float, float]:
        """(roll, pitch) bias at power-up [rad]."""
        return (float(self._initial_bias[0]), float(self._initial_bias[1]))

    @property
    def gyro_bias(self) -> tuple[float, float, float]:
        """Constant (p, q, r) gyro bias, IMU frame [rad/s]."""
        b = self._gyro_bias
        return (float(b[0]), float(b[1]), float(b[2]))

    def bias_at(self, t: float) -> tuple[float, float]:
        """(roll, pitch) bias at time ``t`` [rad]; the power-up value before ``t_boot``."""
        since = t - self.t_boot
        decay = math.exp(-(0.0 if since < 0.0 else since) / self.time_constant_s)  # max(·, 0)
        f0, f1 = self._final_f
        i0, i1 = self._initial_f
        return (f0 + (i0 - f0) * decay, f1 + (i1 - f1) * decay)

    def _noise(self) -> list[float]:
        """Next (roll, pitch, p, q, r) noise draw; standard normals drawn in blocks (one numpy
        call per ``_NOISE_BLOCK`` samples instead of two per sample)."""
        if self._noise_i >= len(self._noise_buf):
            pr = self.params
            z = self._rng.standard_normal((_NOISE_BLOCK, 5))
            z[:, :2] *= pr.angle_noise_rad
            z[:, 2:] *= pr.gyro_noise_rad_s
            self._noise_buf = z.tolist()
            self._noise_i = 0
        n = self._noise_buf[self._noise_i]
        self._noise_i += 1
        return n

    def sample(self, t: float, state: np.ndarray) -> ImuSample:
        """Read the IMU at time ``t`` [s] given the truth state; call with ``t`` increasing."""
        t_last = self._t_last
        if t_last is not None and t < t_last:
            raise ValueError(f"IMU sampled at t={t} s before the previous sample {t_last} s")
        n = self._noise() if self.params.noise_enabled else _NO_NOISE
        b_roll, b_pitch = self.bias_at(t)
        phi, theta, psi, sp, sq, sr = state[_PHI : _R + 1].tolist()
        roll = phi + b_roll + n[0]
        pitch = -theta + b_pitch + n[1]
        g0, g1, g2 = self._gyro_f
        p = sp + g0 + n[2]
        q = -sq + g1 + n[3]
        r = -sr + g2 + n[4]
        if self._yaw is None or t_last is None:
            self._yaw = -psi
        else:
            cos_pitch = math.cos(pitch)
            yaw_rate = (math.sin(roll) * q + math.cos(roll) * r) / (
                1e-3 if cos_pitch < 1e-3 else cos_pitch  # max(cos θ, 1e-3)
            )
            self._yaw += yaw_rate * (t - t_last)
        self._t_last = t
        return ImuSample(t, roll, pitch, self._yaw, p, q, r)
