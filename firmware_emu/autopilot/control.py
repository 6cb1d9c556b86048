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
        self._pulse_lo, self._pulse_hi = params.pulse_min_us, params.pulse_max_us
        # per axis: (angle P, rate limit, rate P, output limit), what one axis of the loop reads
        self._axis_gains = tuple(
            zip(self._angle_p, self._rate_lim, self._kp, self._u_lim, strict=True)
        )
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
        rate_sp = [0.0, 0.0, 0.0]
        rate_err = [0.0, 0.0, 0.0]
        u = [0.0, 0.0, 0.0]
        u_clipped = [False, False, False]
        integ = self.integrators_us
        for i, (k_angle, rate_lim, kp, u_lim) in enumerate(self._axis_gains):
            e = float(attitude_sp[i]) - float(attitude[i])
            if i == 2:
                e = wrap_angle(e)
            rs = _clamp(k_angle * e, rate_lim)
            re = rs - float(rates[i])
            ur = kp * re + integ[i]
            ui = _clamp(ur, u_lim)
            rate_sp[i], rate_err[i], u[i], u_clipped[i] = rs, re, ui, ui != ur
        u0, u1, u2 = u
        lo, hi = self._pulse_lo, self._pulse_hi
        pulses = []
        motor_sat = False
        for m0, m1, m2 in self._mixer:
            raw = thrust_us + m0 * u0 + m1 * u1 + m2 * u2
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
            integ[i] = _clamp(integ[i] + self._ki[i] * rate_err[i] * dt, self._i_lim[i])
        self.rate_setpoint = rate_sp
        self.command_us = u
        self.saturated = any_sat
        return tuple(pulses)
