"""The onboard attitude law (THESIS-NOTES §6): P on angle → rate setpoint, PI on rate → mixer.

Pure and stateful only in its integrators. IMU frame throughout. Anti-windup is a clamp on the
integrator plus conditional integration: while an axis command or any motor pulse saturates, the
integrator is not moved further in the direction of the command.
"""

from __future__ import annotations

import math

import numpy as np

from firmware_emu.autopilot_params import AutopilotParams

_TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Angle wrapped to [−π, π] [rad]."""
    return math.remainder(a, _TWO_PI)


class AttitudeController:
    """Cascaded P (angle) → PI (rate) controller with a mixer, for one vehicle."""

    def __init__(self, params: AutopilotParams) -> None:
        self.params = params
        self._mixer = np.array(params.mixer, dtype=float)
        self._angle_p = np.array(params.angle_p)
        self._rate_lim = np.array(params.rate_limit_rad_s)
        self._kp = np.array(params.rate_p_us)
        self._ki = np.array(params.rate_i_us)
        self._i_lim = np.array(params.integrator_limit_us)
        self._u_lim = np.array(params.output_limit_us)
        self.integrators_us = np.zeros(3)  # I terms [µs]
        self.rate_setpoint = np.zeros(3)  # last rate setpoint [rad/s]
        self.command_us = np.zeros(3)  # last (roll, pitch, yaw) command [µs]
        self.saturated = False  # last step saturated an axis or a motor

    def reset(self) -> None:
        """Zero the integrators (on disarm, kill, arm)."""
        self.integrators_us[:] = 0.0
        self.rate_setpoint[:] = 0.0
        self.command_us[:] = 0.0
        self.saturated = False

    def update(
        self,
        attitude_sp: np.ndarray,
        attitude: np.ndarray,
        rates: np.ndarray,
        thrust_us: float,
        dt: float,
    ) -> np.ndarray:
        """One loop iteration; returns the per-motor pulses clamped to [pulse_min, pulse_max].

        ``attitude_sp``, ``attitude``: (roll, pitch, yaw) [rad]; ``rates``: (p, q, r) [rad/s];
        ``thrust_us``: collective [µs]; ``dt``: time since the last iteration [s].
        """
        pr = self.params
        err = np.asarray(attitude_sp, dtype=float) - np.asarray(attitude, dtype=float)
        err[2] = wrap_angle(float(err[2]))
        rate_sp = np.clip(self._angle_p * err, -self._rate_lim, self._rate_lim)
        rate_err = rate_sp - np.asarray(rates, dtype=float)
        u_raw = self._kp * rate_err + self.integrators_us
        u = np.clip(u_raw, -self._u_lim, self._u_lim)
        raw = thrust_us + self._mixer @ u
        pulses = np.clip(raw, pr.pulse_min_us, pr.pulse_max_us)
        motor_sat = bool(np.any(raw != pulses))
        axis_sat = (u != u_raw) | motor_sat
        # Conditional integration: a saturated axis may only integrate back out of saturation.
        pushing = np.sign(rate_err) == np.sign(u)
        allow = ~(axis_sat & pushing)
        step = np.where(allow, self._ki * rate_err * dt, 0.0)
        self.integrators_us = np.clip(self.integrators_us + step, -self._i_lim, self._i_lim)
        self.rate_setpoint = rate_sp
        self.command_us = u
        self.saturated = bool(np.any(axis_sat))
        return np.asarray(pulses, dtype=float)
