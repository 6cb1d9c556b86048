"""replay_truth: errors, lag and clock offset of an estimate against the truth, on signals whose
delay, noise and offset are known (and on the station's own alpha-beta filter)."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from groundstation.replay.truth import Series, Tracks, clock_offset, error_at, fit_lag
from groundstation.station.estimation import AlphaBetaFilter, AlphaBetaParams

TRUTH_HZ, EST_HZ = 100.0, 20.0  # the emulator's truth log and the station's records


def wobble(t: np.ndarray) -> np.ndarray:
    """A 3-D trajectory (m): a different sine on each axis."""
    return np.stack(
        [0.5 * np.sin(2 * np.pi * 0.5 * t), 0.3 * np.cos(2 * np.pi * 0.3 * t), 1.0 + 0.2 * t], 1
    )


def truth(duration_s: float = 10.0, f: object = wobble, t0: float = 0.0) -> Series:
    t = t0 + np.arange(0.0, duration_s, 1.0 / TRUTH_HZ)
    return Series.of(t, f(t - t0))  # type: ignore[operator]


def delayed(
    delay_s: float, noise_m: float = 0.0, seed: int = 0, duration_s: float = 10.0
) -> Series:
    """The estimate: the trajectory `delay_s` late, sampled at 20 Hz (times off the truth's
    grid), plus white noise."""
    t = np.arange(0.013, duration_s, 1.0 / EST_HZ)
    x = wobble(t - delay_s) + np.random.default_rng(seed).normal(0.0, noise_m, (len(t), 3))
    return Series.of(t, x)


def test_a_sine_moved_by_40_ms_gives_40_ms() -> None:
    fit = fit_lag(truth(), delayed(0.040, noise_m=0.002), 1.0, 10.0)
    assert fit.lag_s == pytest.approx(0.040, abs=0.002)
    assert fit.why == "" and fit.samples == 180
    assert fit.rms == pytest.approx(0.002 * math.sqrt(3), rel=0.2)  # only the noise is left
    assert fit.rms_at_zero > 5 * fit.rms


def test_a_2_s_window_resolves_the_lag_too() -> None:
    for delay in (0.0, 0.013, 0.040, 0.151, 0.280):
        fit = fit_lag(truth(), delayed(delay, noise_m=0.002, seed=3), 6.0, 8.0)
        assert fit.lag_s == pytest.approx(delay, abs=0.002), delay


def test_equal_signals_give_zero_lag_and_no_error() -> None:
    tr = truth()
    est = Series.of(tr.t[::5], tr.x[::5])
    fit = fit_lag(tr, est, 1.0, 9.0)
    assert fit.lag_s == pytest.approx(0.0, abs=2e-4)
    assert fit.rms < 1e-4
    assert error_at(tr, est, 5.0) == pytest.approx(0.0, abs=1e-12)


def test_a_stationary_vehicle_has_no_lag() -> None:
    still = truth(f=lambda t: np.tile([0.5, -0.2, 1.0], (len(t), 1)))
    est = Series.of(np.arange(0, 10, 0.05), np.tile([0.5, -0.2, 1.0], (200, 1)))
    fit = fit_lag(still, est, 1.0, 9.0)
    assert fit.lag_s is None and fit.why == "truth still"
    noisy = Series.of(est.t, est.x + np.random.default_rng(1).normal(0, 0.002, est.x.shape))
    fit = fit_lag(still, noisy, 1.0, 9.0)
    assert fit.lag_s is None and fit.rms == pytest.approx(0.002 * math.sqrt(3), rel=0.2)


def test_a_hover_wobble_smaller_than_the_noise_has_no_lag() -> None:
    def hover(t: np.ndarray) -> np.ndarray:
        return np.stack([1e-3 * np.sin(2 * np.pi * 0.5 * t), 0 * t, 1.0 + 0 * t], 1)

    tr = truth(f=hover)
    te = np.arange(0.013, 10, 0.05)
    est = Series.of(te, hover(te - 0.04) + np.random.default_rng(2).normal(0, 0.002, (200, 3)))
    assert fit_lag(tr, est, 1.0, 9.0).lag_s is None


def test_a_delay_beyond_the_scan_is_not_reported_as_its_end() -> None:
    fit = fit_lag(truth(), delayed(0.45), 1.0, 10.0)
    assert fit.lag_s is None and fit.why == "lag beyond the scan"


def test_too_few_estimates_in_the_window() -> None:
    fit = fit_lag(truth(), delayed(0.04), 5.0, 5.1)
    assert fit.lag_s is None and fit.why == "too few samples" and fit.samples == 2


def test_error_at_the_newest_estimate_against_the_interpolated_truth() -> None:
    tr = Series.of([0.0, 1.0, 2.0], [[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    est = Series.of([0.25, 1.5], [[0.25, 0.03, 0.0], [1.5, 0.0, 0.04]])
    assert error_at(tr, est, 0.2) is None  # no estimate yet
    assert error_at(tr, est, 1.0) == pytest.approx(0.03)  # the 0.25 s estimate, truth at 0.25
    assert error_at(tr, est, 1.9) == pytest.approx(0.04)  # the 1.5 s one: x = 1.5 exactly
    assert error_at(Series.of([5.0, 6.0], [[0, 0, 0]] * 2), est, 1.9) is None  # no truth then


def test_clock_offset_meets_two_programs_clocks() -> None:
    """The emulator's clock runs 0.48 s ahead of the station's: what the station received at
    its time t is the truth at emulator time t + 0.48."""
    tr = truth(20.0)
    tr_station = tr.shifted(-0.48)
    rx = Series.of(tr_station.t[150:1800], tr_station.x[150:1800])
    assert clock_offset(tr, rx) == pytest.approx(-0.48, abs=5e-4)
    assert clock_offset(tr, tr) == pytest.approx(0.0, abs=5e-4)
    still = Series.of(tr.t, np.ones_like(tr.x))
    assert clock_offset(still, Series.of(tr.t, np.ones_like(tr.x))) is None


def test_tracks_give_errors_and_both_lags_for_a_snapshot() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    p = wobble(t)
    v = np.gradient(p, t, axis=0)
    te = np.arange(0.013, 10.0, 0.05)
    tp, tv = Series.of(t, p), Series.of(t, v)
    ep = Series.of(te, tp.at(te - 0.030))
    ev = Series.of(te, tv.at(te - 0.070))
    n = Tracks(tp, tv, ep, ev).numbers(6.0, window_s=2.0)
    assert n.position.lag_s == pytest.approx(0.030, abs=0.001)
    assert n.velocity.lag_s == pytest.approx(0.070, abs=0.001)
    tk = te[te <= 6.0][-1]
    want = float(np.linalg.norm(tp.at(tk - 0.030) - tp.at(tk)))
    assert n.position_error_m == pytest.approx(want, rel=1e-6) and want > 0.005


def _alpha_beta_delays(
    alpha: float, beta: float, period_s: float, f_hz: float
) -> tuple[float, float]:
    """Phase delays [s] of the alpha-beta filter's position and velocity outputs at f_hz: from
    its transfer function s_k = A s_(k-1) + B z_k, H(ω) = (I − A e^(−jωT))⁻¹ B."""
    w, T = 2 * math.pi * f_hz, period_s
    a = np.array([[1 - alpha, (1 - alpha) * T], [-beta / T, 1 - beta]])
    b = np.array([alpha, beta / T])
    h = np.linalg.solve(np.eye(2) - a * cmath.exp(-1j * w * T), b)
    pos = -cmath.phase(h[0]) / w
    vel = -(cmath.phase(h[1]) - math.pi / 2) / w  # against the true velocity, jω
    return pos, vel


def test_the_stations_filter_lags_as_its_transfer_function_says() -> None:
    """The station's own alpha-beta filter (Kalata's gains at 20 Hz) on a 0.5 Hz sine sampled
    without noise: the fitted lags match the filter's phase delays."""
    params = AlphaBetaParams(accel_sigma_m_s2=0.5, meas_sigma_m=0.001)  # a slow, laggy tuning
    T = 1 / EST_HZ
    alpha, beta = params.gains(T)
    tt = np.arange(0.0, 20.0, 0.01)
    p = np.stack([0.5 * np.sin(np.pi * tt), 0 * tt, 1 + 0 * tt], 1)
    v = np.stack([0.5 * np.pi * np.cos(np.pi * tt), 0 * tt, 0 * tt], 1)
    f = AlphaBetaFilter(params)
    te = np.arange(0.0, 20.0, T)
    est = [f.update(tk, np.array([0.5 * math.sin(math.pi * tk), 0, 1])) for tk in te]
    ep = Series.of(te, [e[0] for e in est])
    ev = Series.of(te, [e[1] for e in est])
    want_p, want_v = _alpha_beta_delays(alpha, beta, T, 0.5)
    assert want_v > 0.03  # worth measuring: this tuning's velocity is late
    fp = fit_lag(Series.of(tt, p), ep, 10.0, 20.0)
    fv = fit_lag(Series.of(tt, v), ev, 10.0, 20.0, min_motion=0.02)
    assert fp.lag_s == pytest.approx(want_p, abs=0.001)
    assert fv.lag_s == pytest.approx(want_v, abs=0.001)
