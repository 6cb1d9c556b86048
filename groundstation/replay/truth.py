"""How well the station saw a vehicle: its estimates against the emulator's truth. Pure.

Inputs are time series of 3-vectors (`Series`: times [s], xyz): the truth position and
velocity (the emulator's `/VEH/truth/state`), the station's position and velocity estimates
(`/VEH/station`), all on one clock. Outputs:

* `error_at`: |x_est(t_k) − x_true(t_k)| at the newest estimate t_k ≤ t, the truth linearly
  interpolated to the estimate's time (the truth is logged at 100 Hz, the estimate at 20 Hz).
* `fit_lag`: the delay τ ≥ 0 that minimises the RMS of x_est(t) − x_true(t − τ) over a window
  of estimates, and the RMS at that τ. A grid scan (0–300 ms in 2 ms steps) then a parabola
  through the three grid points around the minimum of the mean square. Why: the mean square is
  close to quadratic in τ near its minimum (the truth is smooth over a few ms), so the vertex
  gives sub-millisecond resolution from a 2 ms grid; the scan (not a local descent) cannot be
  caught by a local minimum of a wobbling trajectory, and 151 shifts × a 2 s window of 20 Hz
  estimates is ~6000 interpolations per axis, far under a millisecond.
* `clock_offset`: the shift that maps the emulator's clock onto the station's, from what the
  station received (`/VEH/mocap/pose`, stamped on its clock) against the truth: the two
  programs start their clocks at different instants, so their logs' times differ by ~1 s.

A lag is only a number when the truth moved enough over the window for a shift to matter
(`LagFit.lag_s` is None otherwise, and `why` says which test failed): a vehicle at rest
explains any τ equally well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

MAX_LAG_S = 0.3  # the lag scan's range [s]: the station's filter and transport, not a clock offset
LAG_STEP_S = 0.002  # its grid [s]; refined by a parabola
WINDOW_S = 2.0  # the window a snapshot's lag is fitted over [s]
MIN_MOTION_M = 0.005  # position: the shift range must move the truth at least this much [m]
MIN_MOTION_M_S = 0.02  # velocity: likewise [m/s]


@dataclass(frozen=True)
class Series:
    """Samples of a 3-vector: `t` (N,) strictly increasing [s], `x` (N, 3) (SI units)."""

    t: Array
    x: Array

    @classmethod
    def of(cls, t: npt.ArrayLike, x: npt.ArrayLike) -> Series:
        """Sorted by time, repeated times dropped (the first kept), as float arrays."""
        ta = np.asarray(t, dtype=float).reshape(-1)
        xa = np.asarray(x, dtype=float).reshape(-1, 3)
        if len(ta) != len(xa):
            raise ValueError(f"Series: {len(ta)} times but {len(xa)} samples")
        order = np.argsort(ta, kind="stable")
        ta, xa = ta[order], xa[order]
        keep = np.ones(len(ta), dtype=bool)
        keep[1:] = np.diff(ta) > 0.0
        return cls(ta[keep], xa[keep])

    def __len__(self) -> int:
        return len(self.t)

    def shifted(self, dt_s: float) -> Series:
        """The same samples `dt_s` later."""
        return Series(self.t + dt_s, self.x)

    def at(self, tq: npt.ArrayLike) -> Array:
        """Linear interpolation at times `tq` (any shape S) → (S…, 3); held outside the data."""
        q = np.asarray(tq, dtype=float)
        flat = q.reshape(-1)
        out = np.empty((len(flat), 3))
        for k in range(3):
            out[:, k] = np.interp(flat, self.t, self.x[:, k])
        return out.reshape(*q.shape, 3)

    def between(self, t_from: float, t_to: float, pad_s: float = 0.0) -> Series:
        """The samples in [t_from − pad, t_to + pad], plus one either side (for interpolation)."""
        i = max(0, int(np.searchsorted(self.t, t_from - pad_s, "left")) - 1)
        j = min(len(self.t), int(np.searchsorted(self.t, t_to + pad_s, "right")) + 1)
        return Series(self.t[i:j], self.x[i:j])


@dataclass(frozen=True)
class LagFit:
    """The best delay of an estimate behind the truth over a window, and what is left."""

    lag_s: float | None  # None: no meaningful lag (see `why`)
    rms: float  # RMS of x_est(t) − x_true(t − lag) (lag 0 when lag_s is None), signal's unit
    rms_at_zero: float  # RMS of x_est(t) − x_true(t)
    motion: float  # RMS of x_true(t) − x_true(t − max_lag): how much a shift can matter
    samples: int  # estimates in the window
    why: str = (
        ""  # "" | "too few samples" | "truth still" | "lag beyond the scan" | "no clear minimum"
    )


def error_at(truth: Series, est: Series, t: float) -> float | None:
    """|x_est − x_true| at the newest estimate at or before t (None: no estimate, no truth)."""
    k = int(np.searchsorted(est.t, t, "right")) - 1
    if k < 0 or len(truth) == 0:
        return None
    tk = float(est.t[k])
    if tk < truth.t[0] or tk > truth.t[-1]:
        return None
    return float(np.linalg.norm(est.x[k] - truth.at(tk)))


def shift_scan(truth: Series, est: Series, shifts_s: Array) -> Array:
    """Mean square |x_est(t_i) − x_true(t_i − τ)|² over every estimate, for each shift τ."""
    out = np.empty(len(shifts_s))
    per = max(1, 200_000 // max(1, len(est)))  # shifts per chunk: arrays of ~200k samples
    for a in range(0, len(shifts_s), per):
        tq = est.t[None, :] - shifts_s[a : a + per, None]  # (S, N)
        d = est.x[None, :, :] - truth.at(tq)  # (S, N, 3)
        out[a : a + per] = np.einsum("snk,snk->s", d, d) / max(1, len(est))
    return out


def _vertex(shifts_s: Array, ms: Array) -> float:
    """The parabola's vertex through the grid minimum and its neighbours (clamped to them)."""
    k = int(np.argmin(ms))
    if len(ms) < 3:
        return float(shifts_s[k])
    c = min(max(k, 1), len(ms) - 2)  # at an end, the parabola through the three end points
    m0, m1, m2 = ms[c - 1], ms[c], ms[c + 1]
    curv = m0 - 2.0 * m1 + m2
    step = float(shifts_s[c + 1] - shifts_s[c])
    if curv <= 0.0:
        return float(shifts_s[k])
    tau = float(shifts_s[c]) + 0.5 * step * float(m0 - m2) / float(curv)
    return min(max(tau, float(shifts_s[max(0, k - 1)])), float(shifts_s[min(len(ms) - 1, k + 1)]))


def best_shift(truth: Series, est: Series, lo_s: float, hi_s: float, step_s: float) -> float:
    """The τ in [lo, hi] minimising the mean square of x_est(t) − x_true(t − τ): grid + vertex."""
    n = max(3, round((hi_s - lo_s) / step_s) + 1)
    shifts = np.linspace(lo_s, hi_s, n)
    return min(max(_vertex(shifts, shift_scan(truth, est, shifts)), lo_s), hi_s)


def fit_lag(
    truth: Series,
    est: Series,
    t_from: float,
    t_to: float,
    *,
    max_lag_s: float = MAX_LAG_S,
    step_s: float = LAG_STEP_S,
    min_motion: float = MIN_MOTION_M,
    min_samples: int = 5,
) -> LagFit:
    """The delay τ ∈ [0, max_lag] of `est` behind `truth` over estimates in [t_from, t_to].

    Only estimates whose shifted times the truth covers for every τ count, so every τ is
    judged on the same samples. The lag is None when fewer than `min_samples` estimates count,
    when the truth moved less than `min_motion` (in the signal's unit) under a shift of
    max_lag ("truth still"), when the best τ is the scan's end (the true delay may be longer),
    or when the truth moved less than twice the error left at the best τ (the error is not a
    delay, or the minimum is noise: "no clear minimum").
    """
    lo = max(t_from, float(truth.t[0]) + max_lag_s) if len(truth) else t_from
    hi = min(t_to, float(truth.t[-1])) if len(truth) else t_to
    i = int(np.searchsorted(est.t, lo, "left"))
    j = int(np.searchsorted(est.t, hi, "right"))
    win = Series(est.t[i:j], est.x[i:j])
    if len(win) < min_samples:
        nan = float("nan")
        return LagFit(None, nan, nan, nan, len(win), "too few samples")
    tr = truth.between(float(win.t[0]), float(win.t[-1]), max_lag_s)
    n = max(3, round(max_lag_s / step_s) + 1)
    shifts = np.linspace(0.0, max_lag_s, n)
    ms = shift_scan(tr, win, shifts)
    at_zero = float(np.sqrt(ms[0]))
    moved = tr.at(win.t) - tr.at(win.t - max_lag_s)
    motion = float(np.sqrt(np.mean(np.sum(moved * moved, axis=1))))
    tau = min(max(_vertex(shifts, ms), 0.0), max_lag_s)
    d = win.x - tr.at(win.t - tau)
    rms = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
    why = ""
    if motion < min_motion:
        why = "truth still"
    elif int(np.argmin(ms)) == len(ms) - 1:
        why = "lag beyond the scan"
    elif motion < 2.0 * rms:
        why = "no clear minimum"
    if why:
        return LagFit(None, at_zero, at_zero, motion, len(win), why)
    return LagFit(tau, rms, at_zero, motion, len(win))


def clock_offset(
    truth: Series,
    received: Series,
    *,
    max_offset_s: float = 5.0,
    coarse_step_s: float = 0.01,
    coarse_samples: int = 400,
    min_motion_m: float = 0.05,
) -> float | None:
    """The shift d with received(t) ≈ truth(t − d): add d to the truth's times to put them on
    the receiver's clock. None when the truth never moved `min_motion_m` (nothing to align).

    A coarse scan over ±max_offset on at most `coarse_samples` received samples (spread evenly),
    then a 0.5 ms scan ±2 coarse steps around it on all of them, and the vertex.
    """
    if len(truth) < 3 or len(received) < 3:
        return None
    span = np.ptp(truth.x, axis=0)
    if float(np.linalg.norm(span)) < min_motion_m:
        return None
    idx = np.unique(np.linspace(0, len(received) - 1, min(coarse_samples, len(received))))
    sub = Series(received.t[idx.astype(int)], received.x[idx.astype(int)])
    coarse = best_shift(truth, sub, -max_offset_s, max_offset_s, coarse_step_s)
    w = 2.0 * coarse_step_s
    return best_shift(truth, received, coarse - w, coarse + w, 0.0005)


@dataclass(frozen=True)
class Numbers:
    """One snapshot's comparison (SI)."""

    position_error_m: float | None
    velocity_error_m_s: float | None
    position: LagFit
    velocity: LagFit
    window_s: float


@dataclass(frozen=True)
class Tracks:
    """One vehicle's truth and estimates on the station's clock, loaded once per replay."""

    truth_p: Series
    truth_v: Series
    est_p: Series
    est_v: Series
    clock_offset_s: float = 0.0  # added to the truth's times (already applied here)

    def numbers(self, t: float, window_s: float = WINDOW_S) -> Numbers:
        """Errors at the newest estimate ≤ t, lags over the `window_s` before it. O(window)."""
        return Numbers(
            position_error_m=error_at(self.truth_p, self.est_p, t),
            velocity_error_m_s=error_at(self.truth_v, self.est_v, t),
            position=fit_lag(self.truth_p, self.est_p, t - window_s, t),
            velocity=fit_lag(self.truth_v, self.est_v, t - window_s, t, min_motion=MIN_MOTION_M_S),
            window_s=window_s,
        )

    def whole_run(self) -> Numbers:
        """The same over every estimate (errors at the last one)."""
        t0, t1 = float(self.est_p.t[0]), float(self.est_p.t[-1])
        return self.numbers(t1, t1 - t0)
