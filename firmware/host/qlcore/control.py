"""The C attitude loop pieces: `Controller` (the AttitudeController's ``update`` / ``state`` /
``integrators_us``, float32 throughout) and `Estimator` (attitude from raw MPU-6000 words).
"""

from __future__ import annotations

import ctypes as ct
from collections.abc import Sequence

from qlcore.lib import core, f32
from qlcore.structs import MAX_ROTORS, Params


class Controller:
    """The C AttitudeController (float32 throughout)."""

    def __init__(self, params: object) -> None:
        self.c = core()
        self.params = Params.from_py(params)  # kept alive: the C side holds a pointer
        self.buf = self.c.alloc(2)
        self.n = self.params.n_rotors
        self.c.lib.ql_host_ctrl_init(self.buf, ct.byref(self.params))
        self._pulses = (ct.c_float * MAX_ROTORS)()

    def update(
        self,
        sp: Sequence[float],
        att: Sequence[float],
        rates: Sequence[float],
        thrust_us: float,
        dt: float,
    ) -> tuple[float, ...]:
        self.c.lib.ql_host_ctrl_update(
            self.buf, f32(sp), f32(att), f32(rates), thrust_us, dt, self._pulses
        )
        return tuple(self._pulses[: self.n])

    def state(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], bool]:
        i, r, u = (ct.c_float * 3)(), (ct.c_float * 3)(), (ct.c_float * 3)()
        sat = ct.c_int()
        self.c.lib.ql_host_ctrl_state(self.buf, i, r, u, ct.byref(sat))
        return tuple(i), tuple(r), tuple(u), bool(sat.value)

    @property
    def integrators_us(self) -> tuple[float, ...]:
        return self.state()[0]

    @integrators_us.setter
    def integrators_us(self, v: Sequence[float]) -> None:
        self.c.lib.ql_host_ctrl_set_integrators(self.buf, f32(v))


class Estimator:
    """The C attitude estimator fed with raw MPU-6000 words (sensor frame)."""

    def __init__(self, tau_s: float = 1.0, tau_flight_s: float = 0.0) -> None:
        self.c = core()
        self.buf = self.c.alloc(7)
        self.c.lib.ql_host_est_init(self.buf, tau_s, tau_flight_s)
        self._out = (ct.c_float * 10)()

    def update(self, raw7: Sequence[int], dt: float) -> tuple[float, ...]:
        """Returns roll, pitch, yaw, p, q, r, sin roll, cos roll, sin pitch, cos pitch."""
        r = (ct.c_int16 * 7)(*(int(x) for x in raw7))
        self.c.lib.ql_host_est_update(self.buf, r, dt, self._out)
        return tuple(self._out)

    def integrate_yaw(self, on: bool) -> None:
        self.c.lib.ql_host_est_set_integrate_yaw(self.buf, int(on))

    def set_flight(self, on: bool, gyro_bias_rad_s: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        """Armed (``on``): gyro-only, less the calibrated biases (FRD, rad/s)."""
        b = (ct.c_float * 3)(*(float(x) for x in gyro_bias_rad_s))
        self.c.lib.ql_host_est_set_flight(self.buf, int(on), b)
