"""XBee link model: baud pacing, packetisation, latency and jitter, loss, bit errors, outages,
buffer overflow, ordering, determinism, presets (THESIS-NOTES §3)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sps

from firmware_emu.link.errors import LinkError
from firmware_emu.link.model import LinkModel, random_outage_windows
from firmware_emu.link.params import PRESETS, LinkParams, broadcast, node_to_node, perfect

BPS = 1920.0  # 19200 baud, 8N1 [bytes/s]
C = 1.0 / BPS  # one character time [s]


def rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def first_arrival(model: LinkModel, t0: float, t1: float, step: float = 1e-4) -> float:
    """Earliest grid time in [t0, t1] at which something is received."""
    t = t0
    while t <= t1:
        if model.receive(t):
            return t
        t += step
    raise AssertionError("nothing arrived")


# ---------------------------------------------------------------- pacing
def test_perfect_link_delivers_exactly_at_the_baud_rate() -> None:
    m = LinkModel(perfect(), rng())
    m.send(0.0, bytes(range(256)) * 7 + bytes(128))  # 1920 bytes
    got = 0
    for t in np.arange(0.05, 1.0, 0.05):
        got += len(m.receive(float(t)))
        assert got == math.floor(t * BPS + 1e-6)  # byte k done at (k+1)/1920 s
    assert got < 1920
    got += len(m.receive(1.0))
    assert got == 1920 and m.pending() == 0


def test_1920_bytes_at_19200_baud_take_one_second_plus_latency_node_to_node() -> None:
    p = replace(node_to_node(), jitter_s=0.0)
    m = LinkModel(p, rng())
    m.send(0.0, bytes(1920))
    # Continuous stream: every byte is delayed by its own serial time + one packet (store and
    # forward) + RF air time + base latency; the count follows baud/10 within one packet.
    lag = p.base_latency_s + p.rf_overhead_s + 84 / p.rf_bytes_per_s + 84 * C
    got = 0
    for t in np.arange(0.1, 1.0, 0.1):
        got += len(m.receive(float(t)))
        ideal = (t - (lag - 84 * C)) * BPS  # a wire with the radio's fixed delay
        assert ideal - 84 - 1 <= got <= ideal, (t, got, ideal)
        assert got == pytest.approx((t - lag) * BPS, abs=2)
    got += len(m.receive(1.0 + p.base_latency_s))
    assert got < 1920  # not before 1 s + latency
    # The last packet (1920 = 22·84 + 72) closes 3 characters (RO) after the last byte, but its
    # output queues behind the previous packet's 84 bytes: the last byte, too, is 1 s + lag.
    done = 1.0 + lag
    got += len(m.receive(done - 1e-6))
    assert got == 1919
    got += len(m.receive(done))
    assert got == 1920 and m.pending() == 0
    assert m.stats.packets == 23


def test_back_to_back_writes_queue_behind_each_other() -> None:
    m = LinkModel(perfect(), rng())
    m.send(0.0, bytes(96))  # on the wire until 0.05 s
    m.send(0.01, bytes(96))  # waits for the first: done at 0.1 s, not 0.06 s
    assert len(m.receive(0.06)) == math.floor(0.06 * BPS + 1e-6)
    assert len(m.receive(0.1 - 1e-6)) + 115 == 191
    assert len(m.receive(0.1)) == 1


# ---------------------------------------------------------------- latency
def test_single_byte_perfect_link_arrives_after_one_character() -> None:
    m = LinkModel(perfect(), rng())
    m.send(2.0, b"\x42")
    assert m.receive(2.0 + C - 1e-6) == b""
    assert m.receive(2.0 + C) == b"\x42"
    assert m.stats.latency_max_s == pytest.approx(C, abs=1e-12)


def test_single_byte_base_latency_exact_without_jitter() -> None:
    m = LinkModel(replace(perfect(), base_latency_s=0.0123), rng())
    m.send(1.0, b"x")
    assert m.receive(1.0 + C + 0.0123 - 1e-6) == b""
    assert m.receive(1.0 + C + 0.0123) == b"x"


def test_single_byte_xbee_pipeline_latency_exact_without_jitter() -> None:
    p = replace(node_to_node(), jitter_s=0.0)
    m = LinkModel(p, rng())
    m.send(1.0, b"x")
    # in (1 char) + RO silence (3 chars) + air time + base + out (1 char)
    due = 1.0 + 4 * C + p.rf_overhead_s + 1 / p.rf_bytes_per_s + p.base_latency_s + C
    assert m.receive(due - 1e-6) == b""
    assert m.receive(due) == b"x"
    assert m.stats.latency_mean_s == pytest.approx(due - 1.0, abs=1e-12)


def test_jitter_is_uniform_over_its_range_for_sparse_packets() -> None:
    base, jit = 0.05, 0.1
    p = replace(perfect(), base_latency_s=base, jitter_s=jit)
    m = LinkModel(p, rng(3))
    n = 2000
    lat = []
    for i in range(n):  # 0.5 s apart > jitter range: the no-reorder clamp never acts
        t0 = 0.5 * i
        m.send(t0, b"j")
        lat.append(first_arrival(m, t0, t0 + 0.2, step=5e-4) - t0 - C)
    x = np.asarray(lat)
    assert x.min() >= base - 1e-9 and x.max() <= base + jit + 5e-4
    se = jit / math.sqrt(12 * n)
    assert abs(x.mean() - (base + jit / 2 + 2.5e-4)) < 4 * se + 2.5e-4
    assert x.std() == pytest.approx(jit / math.sqrt(12), rel=0.06)
    ks = sps.kstest(x - base, "uniform", args=(0.0, jit + 5e-4))
    assert ks.pvalue > 1e-3


def test_random_outage_windows_reproduce_the_models_draws() -> None:
    p = replace(perfect(), outage_rate_hz=0.5, outage_mean_s=0.3)
    wins = random_outage_windows(p, rng(5), 100.0)
    m = LinkModel(p, rng(5))
    lost_expected = 0
    for i in range(2000):
        t = 0.05 * i
        m.send(t, b"o")
        if any(a <= t + C < b for a, b in wins):
            lost_expected += 1
    m.receive(200.0)
    assert m.stats.bytes_lost_outage == lost_expected > 0


# ---------------------------------------------------------------- loss, BER, outages
def test_packet_loss_rate_matches_probability() -> None:
    p = replace(node_to_node(), loss_prob=0.1)
    m = LinkModel(p, rng(1))
    n = 5000
    msg = bytes(range(10))
    out = bytearray()
    for i in range(n):  # 20 Hz, 10-byte frames: one RF packet each
        m.send(0.05 * i, msg)
        out += m.receive(0.05 * i + 0.049)
    out += m.receive(n * 0.05 + 1.0)
    assert m.stats.packets == n
    lost = m.stats.packets_lost
    sd = math.sqrt(n * 0.1 * 0.9)
    assert abs(lost - 0.1 * n) < 4 * sd  # 500 ± 85
    assert m.stats.bytes_lost_loss == 10 * lost
    assert bytes(out) == msg * (n - lost)  # whole packets vanish, the rest is intact


def test_bit_error_count_matches_ber_times_bits() -> None:
    ber = 1e-3
    p = replace(node_to_node(), bit_error_rate=ber)
    m = LinkModel(p, rng(2))
    sent = np.random.default_rng(9).integers(0, 256, size=100_000, dtype=np.uint8).tobytes()
    m.send(0.0, sent)
    got = m.receive(1000.0)
    assert len(got) == len(sent)
    diff = np.frombuffer(got, np.uint8) ^ np.frombuffer(sent, np.uint8)
    flips = int(np.unpackbits(diff).sum())
    expected = ber * 8 * len(sent)  # 800
    assert abs(flips - expected) < 4 * math.sqrt(expected)
    assert m.stats.bit_errors == flips


@pytest.mark.parametrize("preset", ["perfect", "node-to-node"])
def test_outage_window_drops_exactly_what_is_sent_inside(preset: str) -> None:
    p = replace(PRESETS[preset], jitter_s=0.0, outages=((1.0, 2.0), (3.0, 3.3)))
    m = LinkModel(p, rng())
    out = bytearray()
    for i in range(100):  # 20 Hz, 10-byte frames tagged with their index
        t = 0.01 + 0.05 * i
        m.send(t, bytes([i]) * 10)
        out += m.receive(t + 0.04)
    out += m.receive(10.0)
    inside = {i for i in range(100) if 1.0 <= 0.01 + 0.05 * i < 2.0 or 3.0 <= 0.01 + 0.05 * i < 3.3}
    assert len(inside) == 20 + 6
    assert bytes(out) == b"".join(bytes([i]) * 10 for i in range(100) if i not in inside)
    assert m.stats.bytes_lost_outage == 10 * len(inside)


def test_random_outages_cover_the_expected_fraction_of_time() -> None:
    rate, mean = 0.1, 2.0  # up 10 s, down 2 s on average → 1/6 of the time down
    p = replace(node_to_node(), outage_rate_hz=rate, outage_mean_s=mean)
    m = LinkModel(p, rng(4))
    n = 30_000
    for i in range(n):
        m.send(0.1 * i, b"abcd")
        m.receive(0.1 * i + 0.09)
    frac = m.stats.packets_lost / m.stats.packets
    assert 0.13 < frac < 0.21, frac


# ---------------------------------------------------------------- packetisation, buffer
def test_packetisation_timeout_merges_writes_closer_than_ro() -> None:
    m = LinkModel(node_to_node(), rng())
    m.send(0.0, b"ab")  # on the wire until 2C
    m.send(2 * C + 2 * C, b"cd")  # 2 characters of silence < RO = 3: same packet
    m.send(1.0, b"ef")  # long silence: new packet
    assert m.receive(2.0) == b"abcdef"
    assert m.stats.packets == 2


def test_long_write_is_split_into_full_rf_packets() -> None:
    m = LinkModel(node_to_node(), rng())
    m.send(0.0, bytes(84 * 3 + 1))
    m.receive(5.0)
    assert m.stats.packets == 4


def test_buffer_overflow_drops_and_counts() -> None:
    # The radio is held for 10 s by the first packet: the 200-byte buffer fills with it, the
    # next full packet and 32 bytes of the open one; the rest of the 1000-byte write is dropped.
    p = replace(node_to_node(), rf_overhead_s=10.0)
    m = LinkModel(p, rng())
    m.send(0.0, bytes(1000))
    assert m.stats.bytes_dropped_overflow == 800
    assert m.pending() == 200
    got = m.receive(100.0)
    assert len(got) == 200 and m.pending() == 0
    # Once the radio has freed the buffer, writes get through again.
    m.send(200.0, bytes(50))
    assert len(m.receive(300.0)) == 50
    assert m.stats.bytes_dropped_overflow == 800


def test_nominal_traffic_never_overflows_node_to_node() -> None:
    m = LinkModel(node_to_node(), rng())
    m.send(0.0, bytes(20_000))  # saturate the serial line for ~10 s
    assert len(m.receive(20.0)) == 20_000
    assert m.stats.bytes_dropped_overflow == 0


# ---------------------------------------------------------------- ordering, determinism
sends = st.lists(
    st.tuples(st.floats(0.0, 0.3), st.integers(0, 150), st.floats(0.0, 0.5)),
    min_size=1,
    max_size=30,
)


@settings(max_examples=150, deadline=None)
@given(sends=sends, preset=st.sampled_from(sorted(PRESETS)), seed=st.integers(0, 2**16))
def test_never_reorders_and_delivers_everything_without_loss(
    sends: list[tuple[float, int, float]], preset: str, seed: int
) -> None:
    p = replace(PRESETS[preset], loss_prob=0.0, jitter_s=0.5, buffer_bytes=None)
    m = LinkModel(p, rng(seed))
    sent = bytearray()
    got = bytearray()
    t = 0.0
    for dt, n, dr in sends:
        t += dt
        data = bytes((len(sent) + k) % 251 for k in range(n))
        m.send(t, data)
        sent += data
        got += m.receive(t + dr)
        assert bytes(got) == bytes(sent[: len(got)])  # always a prefix: no reordering
        t += dr
    got += m.receive(t + 10.0)
    assert bytes(got) == bytes(sent)
    assert m.pending() == 0


def _is_subsequence(a: bytes, b: bytes) -> bool:
    it = iter(b)
    return all(x in it for x in a)


@settings(max_examples=100, deadline=None)
@given(sends=sends, seed=st.integers(0, 2**16))
def test_lossy_link_output_is_a_subsequence_and_accounting_balances(
    sends: list[tuple[float, int, float]], seed: int
) -> None:
    p = replace(broadcast(), loss_prob=0.3, buffer_bytes=120, outages=((0.5, 1.0),))
    m = LinkModel(p, rng(seed))
    sent = bytearray()
    got = bytearray()
    t = 0.0
    for dt, n, dr in sends:
        t += dt
        data = bytes((len(sent) + k) % 251 for k in range(n))
        m.send(t, data)
        sent += data
        got += m.receive(t + dr)
        t += dr
    got += m.receive(t + 100.0)
    assert _is_subsequence(bytes(got), bytes(sent))
    s = m.stats
    assert s.bytes_delivered == len(got)
    assert s.bytes_delivered + s.bytes_lost == s.bytes_sent == len(sent)
    assert m.pending() == 0


def _run(params: LinkParams, seed: int) -> tuple[bytes, tuple[int, int, float, float]]:
    m = LinkModel(params, rng(seed))
    out = bytearray()
    src = np.random.default_rng(77)
    for i in range(400):
        m.send(0.05 * i, src.integers(0, 256, size=16, dtype=np.uint8).tobytes())
        out += m.receive(0.05 * i + 0.03)
    out += m.receive(100.0)
    s = m.stats
    return bytes(out), (s.packets_lost, s.bit_errors, s.latency_sum_s, s.latency_max_s)


def test_same_seed_same_output_different_seed_differs() -> None:
    p = replace(broadcast(), bit_error_rate=1e-3, loss_prob=0.05, outage_rate_hz=0.2,
                outage_mean_s=0.5)  # fmt: skip
    assert _run(p, 11) == _run(p, 11)
    assert _run(p, 11) != _run(p, 12)


def test_effects_draw_from_independent_streams() -> None:
    # Turning bit errors on does not change which packets are lost or their latencies.
    p = replace(broadcast(), loss_prob=0.2)
    a = _run(p, 5)[1]
    b = _run(replace(p, bit_error_rate=1e-3), 5)[1]
    assert a[0] == b[0] and a[2] == b[2] and b[1] > 0


def test_time_going_backwards_is_refused() -> None:
    m = LinkModel(perfect(), rng())
    m.receive(1.0)
    with pytest.raises(LinkError, match="backwards"):
        m.send(0.5, b"x")


@pytest.mark.parametrize(
    "kw",
    [{"baud": 0}, {"loss_prob": 1.5}, {"bit_error_rate": -1e-3}, {"jitter_s": -1.0},
     {"outages": ((2.0, 1.0),)}, {"outage_rate_hz": 1.0}, {"packet_bytes": 0},
     {"buffer_bytes": 0}],
)  # fmt: skip
def test_invalid_parameters_are_refused(kw: dict[str, object]) -> None:
    with pytest.raises(LinkError):
        LinkParams(**kw)  # type: ignore[arg-type]


# ---------------------------------------------------------------- presets
def _mean_max_latency(params: LinkParams, seed: int = 0) -> tuple[float, float]:
    m = LinkModel(params, rng(seed))
    for i in range(1200):  # 60 s of 16-byte frames at 20 Hz
        m.send(0.05 * i, bytes(16))
        m.receive(0.05 * i + 0.04)
    m.receive(100.0)
    return m.stats.latency_mean_s, m.stats.latency_max_s


def test_broadcast_latency_is_about_a_second_node_to_node_a_few_ms() -> None:
    b_mean, b_max = _mean_max_latency(broadcast())
    n_mean, n_max = _mean_max_latency(node_to_node())
    # Broadcast: U(0.6, 1.4) s per packet, pushed up by the no-reorder clamp at 20 Hz.
    assert 0.9 < b_mean < 1.45 and b_max < 1.4 + 0.05
    # Node-to-node: 5–8 ms + 16-byte serial time twice (2 × 8.3 ms) + RO + air time.
    assert 0.015 < n_mean < 0.03 and n_max < 0.035
    assert b_mean > 30 * n_mean


def test_presets_by_name() -> None:
    assert set(PRESETS) == {"node-to-node", "broadcast", "perfect"}
    for p in PRESETS.values():
        assert p.baud == 19200 and p.bytes_per_s == BPS
    assert PRESETS["broadcast"].base_latency_s + PRESETS["broadcast"].jitter_s / 2 == 1.0
    assert PRESETS["node-to-node"].loss_prob == 0.0 == PRESETS["perfect"].loss_prob
