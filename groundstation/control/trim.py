"""Integral trim on position error, added to the PD's acceleration (not in the thesis).

Why: the thesis's laws (4.1, 3.25) are PD only, so any steady acceleration error leaves a steady
position error ``Δa / Kp``. In the coupling scenarios two such errors matter: the IMU's residual
roll/pitch bias after a short calibration (a 1° residual is 0.17 m/s², 85 mm at Kp = 2, against a
15 mm capture envelope) and the thrust lost in the upper vehicle's wake beyond what the downwash
map predicts. The trim integrates ``Ki ∫ e dt`` per axis, clamped to ``limit``, only while that
axis's error is inside ``zone_m`` (so take-offs and set-point steps do not wind it up) and not
while the controller output saturates (conditional integration). With the PD gains
used here it stays stable: per axis ``s³ + Kd s² + Kp s + Ki`` needs ``Ki < Kp Kd``.
Pure: time is an argument.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from groundstation.control.errors import ControlError
from groundstation.control.pd import ArrayLike3, Vec3, as_vec3


@dataclass(frozen=True)
class TrimParams:
    ki: Vec3 = (0.6, 0.6, 0.8)  # integral gain per axis [1/s³ = (m/s²)/(m·s)]
    limit_m_s2: Vec3 = (1.5, 1.5, 4.0)  # |trim acceleration| per axis [m/s²]
    zone_m: float = 0.15  # integrate an axis only while its |error| is below this [m]

    def __post_init__(self) -> None:
        if any(k < 0.0 for k in self.ki) or any(lim < 0.0 for lim in self.limit_m_s2):
            raise ControlError("trim gains and limits must be >= 0")


class Trim:
    """The integrator of one controller."""

    def __init__(self, params: TrimParams) -> None:
        self.params = params
        self.acc = np.zeros(3)  # current trim acceleration [m/s²]
        self._t: float | None = None

    def reset(self) -> None:
        self.acc = np.zeros(3)
        self._t = None

    def update(
        self,
        t: float,
        e_pos: ArrayLike3,
        saturated: bool = False,
        ki: tuple[float, float, float] | None = None,
    ) -> np.ndarray:
        """Integrate the position error [m] since the last call; returns the trim [m/s²].

        ``ki`` overrides the gains for this step (a gain-schedule stage's own trim gains).
        """
        e = as_vec3(e_pos, "e_pos")
        dt = 0.0 if self._t is None else min(max(t - self._t, 0.0), 0.5)
        self._t = t
        if not saturated:
            lim = np.asarray(self.params.limit_m_s2)
            e = np.where(np.abs(e) < self.params.zone_m, e, 0.0)
            self.acc = np.clip(
                self.acc + np.asarray(self.params.ki if ki is None else ki) * e * dt, -lim, lim
            )
        return self.acc.copy()
