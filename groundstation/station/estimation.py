"""Velocity from motion-capture positions: an alpha-beta filter with Kalata's gains.

Why this filter: motion capture gives position only, at 10–100 Hz, with ~1 mm noise. A plain
finite difference is noisy at high rates and a low-pass on it adds lag the position loop then
feels. The alpha-beta filter is the steady-state Kalman filter of a constant-velocity model
with white acceleration noise, so its two gains follow from one physical ratio, the tracking
index λ = σ_a T² / σ_m (Kalata 1984): r = (4 + λ − sqrt(8λ + λ²))/4, α = 1 − r²,
β = 2(2 − α) − 4 sqrt(1 − α). Defaults: σ_a = 3 m/s² (the manoeuvres a 20° tilt limit allows),
σ_m = 1 mm (Vicon). It also bridges dropped frames by prediction. Pure: time is an argument.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AlphaBetaParams:
    accel_sigma_m_s2: float = 3.0  # expected acceleration spread [m/s²]
    meas_sigma_m: float = 0.001  # position measurement noise [m]

    def gains(self, period_s: float) -> tuple[float, float]:
        """(α, β) for a given update period [s] (Kalata's relations)."""
        lam = self.accel_sigma_m_s2 * period_s**2 / self.meas_sigma_m
        r = (4.0 + lam - math.sqrt(8.0 * lam + lam * lam)) / 4.0
        alpha = 1.0 - r * r
        beta = 2.0 * (2.0 - alpha) - 4.0 * math.sqrt(1.0 - alpha)
        return alpha, beta


class AlphaBetaFilter:
    """Position and velocity estimate of one body, updated at irregular times."""

    def __init__(self, params: AlphaBetaParams | None = None) -> None:
        self.params = params or AlphaBetaParams()
        self.t: float | None = None
        self.pos = np.zeros(3)
        self.vel = np.zeros(3)
        self._gains_dt = math.nan  # the period and params `_gains` were computed for
        self._gains_of: AlphaBetaParams | None = None
        self._gains = (0.0, 0.0)

    def reset(self, t: float, pos: np.ndarray) -> None:
        self.t = t
        self.pos = np.array(pos, dtype=float)
        self.vel = np.zeros(3)

    def update(self, t: float, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fold in a measurement at time t; returns (position, velocity) estimates."""
        z = np.asarray(pos, dtype=float)
        if self.t is None:
            self.reset(t, z)
            return self.pos.copy(), self.vel.copy()
        dt = t - self.t
        if dt <= 0.0:
            return self.pos.copy(), self.vel.copy()
        if dt != self._gains_dt or self.params is not self._gains_of:
            # frames come at a fixed rate: the gains are those of the last period, mostly
            self._gains_dt, self._gains_of = dt, self.params
            self._gains = self.params.gains(dt)
        alpha, beta = self._gains
        k_vel = beta / dt
        # pred = pos + dt·vel, resid = z − pred, pos = pred + α·resid, vel = vel + (β/dt)·resid,
        # per axis in Python floats: the same IEEE operations as on the arrays, fewer allocations
        new_pos: list[float] = []
        new_vel: list[float] = []
        for zi, pi, vi in zip(z.tolist(), self.pos.tolist(), self.vel.tolist(), strict=True):
            pred = pi + dt * vi
            resid = zi - pred
            new_pos.append(pred + alpha * resid)
            new_vel.append(vi + k_vel * resid)
        self.pos = np.array(new_pos)
        self.vel = np.array(new_vel)
        self.t = t
        return self.pos.copy(), self.vel.copy()

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Estimate at t without a measurement (a dropped frame)."""
        if self.t is None:
            return self.pos.copy(), self.vel.copy()
        return self.pos + (t - self.t) * self.vel, self.vel.copy()
