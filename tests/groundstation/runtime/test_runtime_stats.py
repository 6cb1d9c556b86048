"""The runtime's measurements: period error, rates, remote clocks, echoed-seq latency."""

from __future__ import annotations

import numpy as np
import pytest

from groundstation.mocap.clock import ClockMapper
from groundstation.runtime.stats import (
    LatencyTracker,
    PeriodStats,
    RateMeter,
    Ring,
    downlink_floor_s,
)


def test_period_percentiles_match_numpy_within_a_bin() -> None:
    rng = np.random.default_rng(1)
    dt = 0.05
    jitter = np.abs(rng.normal(0.0, 0.0004, 5000))
    ticks = np.cumsum(dt + jitter)
    ps = PeriodStats(dt)
    for t in ticks:
        ps.tick(float(t))
    err = np.abs(np.diff(ticks) - dt)
    for q in (50, 99):
        got = ps.percentile(q)
        assert got is not None
        assert abs(got - np.percentile(err, q)) <= 1.5 * ps.bin_s
    assert ps.max_s == pytest.approx(err.max())
    assert ps.count == len(err) and ps.overruns == 0
    ps.tick(float(ticks[-1]) + 3 * dt)  # a stall
    assert ps.overruns == 1


def test_rate_meter_counts_over_its_window() -> None:
    r = RateMeter(window_s=2.0)
    for i in range(100):
        r.add(i * 0.05, 16)  # 20 frames/s of 16 bytes
    assert r.rate(4.95) == pytest.approx(16 * 20, rel=0.06)
    assert r.rate(10.0) == 0.0 and r.total == 1600


def test_clock_mapper_tracks_the_lower_envelope_and_restarts_on_a_jump() -> None:
    rng = np.random.default_rng(2)
    cm = ClockMapper(window_s=5.0)
    offset = 123.4  # local − remote
    for k in range(200):
        remote = k * 0.01
        delay = 0.003 + rng.uniform(0.0, 0.004)
        assert not cm.observe(remote + offset + delay, remote)
    assert cm.offset() == pytest.approx(offset + 0.003, abs=2e-4)
    assert cm.to_local(1.0) == pytest.approx(1.0 + offset + 0.003, abs=2e-4)
    # the remote restarts with its clock at 0: a new estimate
    assert cm.observe(200 * 0.01 + offset + 0.01, 0.0)
    assert cm.offset() == pytest.approx(offset + 2.01, abs=1e-9) and cm.resets == 1


def test_latency_from_echoed_seqs_recovers_the_uplink_delay() -> None:
    """Synthetic link: vehicle clock = local + θ; uplink L ~ U(20, 30) ms, downlink D =
    floor + U(0, 5) ms; telemetry at 10 Hz reports the last applied seq (8-bit)."""
    rng = np.random.default_rng(3)
    theta, floor = -50.0, 0.040
    tr = LatencyTracker(floor_s=floor, seq_mask=0xFF)
    applied: list[tuple[int, float]] = []  # (seq, vehicle time applied)
    true_lat = []
    seq = 0
    t_tlm = 0.0
    for k in range(2000):  # 100 s of 20 Hz set points
        s = k * 0.05
        seq = (seq + 1) & 0xFFFF
        tr.sent(s, seq)
        lat = rng.uniform(0.020, 0.030)
        applied.append((seq, s + lat + theta))
        true_lat.append(lat)
        while t_tlm + 0.1 <= s:
            t_tlm += 0.1
            v_now = t_tlm + theta
            last = max((a for a in applied if a[1] <= v_now), key=lambda a: a[1], default=None)
            rx = t_tlm + floor + rng.uniform(0.0, 0.005)
            tr.telemetry(
                rx, v_now, None if last is None else last[0], None if last is None else last[1]
            )
    p50, p99 = tr.percentiles()
    assert p50 is not None and p99 is not None
    # unbiased up to the downlink jitter's floor (here ≤ the envelope's few-µs error)
    assert p50 == pytest.approx(0.025, abs=0.002)
    assert 0.027 < p99 <= 0.0305
    assert tr.matched > 900 and tr.unmatched == 0


def test_latency_never_matches_a_stale_send_after_seq_wrap() -> None:
    tr = LatencyTracker(floor_s=0.0, seq_mask=0xFF, max_age_s=2.0)
    tr.sent(0.0, 5)
    tr.telemetry(0.1, 0.1, None, None)
    assert tr.telemetry(20.0, 20.0, 5, 19.95) is None  # seq 5 again, 20 s later: unmatched
    assert tr.unmatched == 1


def test_downlink_floor_model() -> None:
    # 46-byte telemetry at 19200 baud: 24 ms per pass; the XBee stores and forwards
    assert downlink_floor_s(46, 19200, "wire") == pytest.approx(46 * 10 / 19200)
    assert downlink_floor_s(46, 19200, "xbee") == pytest.approx((2 * 46 + 3) * 10 / 19200)


def test_a_ring_keeps_the_newest_samples_in_fixed_memory() -> None:
    r = Ring(4)
    assert len(r) == 0 and r.max() is None and r.percentile(99) is None
    for x in (9.0, 1.0, 2.0, 3.0, 4.0, 5.0):  # 9 and 1 pushed out by the newest four
        r.add(x)
    assert len(r) == 4 and r.count == 6 and r.capacity == 4
    assert sorted(r.values()) == [2.0, 3.0, 4.0, 5.0]
    assert r.max() == 5.0 and r.percentile(50) == 3.5
    buf = r.values().base
    for x in range(1000):
        r.add(float(x))
    assert r.values().base is buf and r.max() == 999.0  # the same buffer, never grown
    with pytest.raises(ValueError):
        Ring(0)
