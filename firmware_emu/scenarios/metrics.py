"""Measured outcomes of a run: step-response figures, deviations, saturation. Pure numpy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepMetrics:
    """Response of one axis to a set-point step from y0 to y1 at t0."""

    overshoot_frac: float  # peak beyond y1 as a fraction of |y1 − y0| (0 if none)
    settling_time_s: float  # last time outside the band, after t0 [s]; inf if never settled
    steady_error_m: float  # mean |y − y1| over the last second of the window [m]
    rise_time_s: float  # 10 % → 90 % of the step [s]; inf if not reached


def step_metrics(
    t: np.ndarray, y: np.ndarray, t0: float, t1: float, y0: float, y1: float, band: float
) -> StepMetrics:
    """Step metrics of samples ``y(t)`` over the window [t0, t1)."""
    sel = (t >= t0) & (t < t1)
    tt, yy = t[sel], y[sel]
    step = y1 - y0
    if tt.size == 0:
        return StepMetrics(math.nan, math.inf, math.nan, math.inf)
    if abs(step) < 1e-9:
        over = 0.0
    else:
        beyond = (yy - y1) * math.copysign(1.0, step)
        over = max(0.0, float(np.max(beyond)) / abs(step))
    outside = np.abs(yy - y1) > band
    if not outside.any():
        settle = 0.0
    elif outside[-1]:
        settle = math.inf
    else:
        last = int(np.nonzero(outside)[0][-1])
        settle = float(tt[last + 1] - t0)
    tail = tt >= tt[-1] - 1.0
    ss = float(np.mean(np.abs(yy[tail] - y1)))
    rise = math.inf
    if abs(step) > 1e-9:
        frac = (yy - y0) / step
        i10 = np.nonzero(frac >= 0.1)[0]
        i90 = np.nonzero(frac >= 0.9)[0]
        if i10.size and i90.size:
            rise = float(tt[i90[0]] - tt[i10[0]])
    return StepMetrics(over, settle, ss, rise)


def recovery_time(t: np.ndarray, dev: np.ndarray, t0: float, band: float) -> float:
    """Time after t0 until the deviation stays within ``band`` [s]; inf if never."""
    sel = t >= t0
    tt, dd = t[sel], dev[sel]
    outside = dd > band
    if not outside.any():
        return 0.0
    if outside[-1]:
        return math.inf
    last = int(np.nonzero(outside)[0][-1])
    return float(tt[last + 1] - t0)


def fraction_true(flags: np.ndarray) -> float:
    return float(np.mean(flags)) if flags.size else 0.0


@dataclass(frozen=True)
class Criterion:
    """One pass/fail check: ``value`` against ``limit`` with the relation ``op``."""

    name: str
    value: float
    limit: float
    op: str = "<="  # "<=" or ">="

    @property
    def ok(self) -> bool:
        if math.isnan(self.value):
            return False
        return self.value <= self.limit if self.op == "<=" else self.value >= self.limit

    def describe(self) -> str:
        mark = "PASS" if self.ok else "FAIL"
        return f"[{mark}] {self.name} = {self.value:.4g} (limit {self.op} {self.limit:.4g})"
