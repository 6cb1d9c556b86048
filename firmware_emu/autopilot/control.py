"""The onboard attitude law (THESIS-NOTES §6): P on angle → rate setpoint, PI on rate → mixer.

Pure and stateful only in its integrators. IMU frame throughout. Anti-windup is a clamp on the
integrator plus conditional integration: while an axis command or any motor pulse saturates, the
integrator is not moved further in the direction of the command.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from firmware_emu.autopilot.params import AutopilotParams

_TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Angle wrapped to [−π, π] [rad]."""
    return math.remainder(a, _TWO_PI)


def _clamp(x: float, lim: float) -> float:
    return -lim if x < -lim else (lim if x > lim else x)


def _sign(x: float) -> int:
    return (x > 0.0) - (x < 0.0)


class AttitudeController:
    """Cascaded P (angle) → PI (rate) controller with a mixer, for one vehicle.

    Written as scalar loops over the three axes and the motors, as the C firmware does it
    (and ~4× faster in CPython than the same law on 3-element numpy arrays).
    """

    def __init__(self, params: AutopilotParams) -> None:
        self.params = params
        self._mixer = tuple(tuple(float(c) for c in row) for row in params.mixer)
        self._angle_p = tuple(float(v) for v in params.angle_p)
        self._rate_lim = tuple(float(v) for v in params.rate_limit_rad_s)
        self._kp = tuple(float(v) for v in params.rate_p_us)
        self._ki = tuple(float(v) for v in params.rate_i_us)
        self._i_lim = tuple(float(v) for v in params.integrator_limit_us)
        self._u_lim = tuple(float(v) for v in params.output_limit_us)
        self.integrators_us = [0.0, 0.0, 0.0]  # I terms [µs]
        self.rate_setpoint = [0.0, 0.0, 0.0]  # last rate setpoint [rad/s]
        self.command_us = [0.0, 0.0, 0.0]  # last (roll, pitch, yaw) command [µs]
        self.saturated = False  # last step saturated an axis or a motor

    def reset(self) -> None:
        """Zero the integrators (on disarm, kill, arm)."""
        self.integrators_us = [0.0, 0.0, 0.0]
        self.rate_setpoint = [0.0, 0.0, 0.0]
        self.command_us = [0.0, 0.0, 0.0]
        self.saturated = False

    def update(
        self,
        attitude_sp: Sequence[float],
        attitude: Sequence[float],
        rates: Sequence[float],
        thrust_us: float,
        dt: float,
    ) -> tuple[float, ...]:
        """One loop iteration; returns the per-motor pulses clamped to [pulse_min, pulse_max].

        ``attitude_sp``, ``attitude``: (roll, pitch, yaw) [rad]; ``rates``: (p, q, r) [rad/s];
        ``thrust_us``: collective [µs]; ``dt``: time since the last iteration [s].
        """
        pr = self.params
        rate_sp = [0.0, 0.0, 0.0]
        rate_err = [0.0, 0.0, 0.0]
        u = [0.0, 0.0, 0.0]
        u_clipped = [False, False, False]
        for i in range(3):
            e = float(attitude_sp[i]) - float(attitude[i])
            if i == 2:
                e = wrap_angle(e)
            rs = _clamp(self._angle_p[i] * e, self._rate_lim[i])
            re = rs - float(rates[i])
            ur = self._kp[i] * re + self.integrators_us[i]
            ui = _clamp(ur, self._u_lim[i])
            rate_sp[i], rate_err[i], u[i], u_clipped[i] = rs, re, ui, ui != ur
        lo, hi = pr.pulse_min_us, pr.pulse_max_us
        pulses = []
        motor_sat = False
        for row in self._mixer:
            raw = thrust_us + row[0] * u[0] + row[1] * u[1] + row[2] * u[2]
            if raw < lo or raw > hi or raw != raw:
                motor_sat = True
                raw = lo if not raw >= lo else hi if raw > hi else raw
            pulses.append(raw)
        # Conditional integration: a saturated axis may only integrate back out of saturation.
        any_sat = motor_sat
        for i in range(3):
            axis_sat = u_clipped[i] or motor_sat
            any_sat = any_sat or axis_sat
            if axis_sat and _sign(rate_err[i]) == _sign(u[i]):
                continue
            self.integrators_us[i] = _clamp(
                self.integrators_us[i] + self._ki[i] * rate_err[i] * dt, self._i_lim[i]
            )
        self.rate_setpoint = rate_sp
        self.command_us = u
        self.saturated = any_sat
        return tuple(pulses)
