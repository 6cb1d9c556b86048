"""The link model's one-step paths against the character-by-character model they replace.

`LinkModel.send` takes a write's characters in one step when nothing can happen between them,
and `receive` hands out a packet's due bytes with one search: `ReferenceLinkModel` below is the
model as it was before (every character through `_char_arrives`, every byte its own entry).
Random traffic over every preset and every fault must give the same bytes at the same times,
the same statistics (latency sums bit for bit) and leave the random streams in the same state.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_emu.link.errors import LinkError
from firmware_emu.link.model import LinkModel
from firmware_emu.link.params import PRESETS, LinkParams
from firmware_emu.link.stats import LinkStats

_EPS = 1e-9


class ReferenceLinkModel:
    """One direction of the link: ``send`` bytes at ``t``, ``receive`` what has arrived by ``t``.

    Times passed to ``send`` and ``receive`` must not decrease. Four independent random streams
    (loss, jitter, bit errors, outages) are spawned from ``rng``, so switching one effect on or
    off does not change the draws of the others.
    """

    def __init__(self, params: LinkParams, rng: np.random.Generator) -> None:
        self.params = params
        self.stats = LinkStats()
        self._rng_loss, self._rng_jitter, self._rng_ber, self._rng_outage = rng.spawn(4)
        self._c = params.char_s
        self._ro_s = params.packetization_chars * self._c
        self._now = -math.inf
        self._uart_free = -math.inf  # sender UART busy until [s]
        self._last_char_end = -math.inf  # end of the last character into the XBee [s]
        self._open: bytearray = bytearray()  # bytes of the packet being collected
        self._open_sent: list[float] = []  # their send times [s]
        self._in_service: deque[tuple[float, int]] = deque()  # (air end [s], bytes) in buffer
        self._buffered = 0  # bytes of closed packets still in the buffer
        self._rf_free = -math.inf  # radio busy until [s]
        self._last_arrival = -math.inf  # arrival of the last packet at the far XBee [s]
        self._dout_free = -math.inf  # far UART busy until [s]
        self._due: deque[tuple[float, int, float]] = deque()  # (due [s], byte, send time [s])
        self._outage_starts: list[float] = []
        self._outage_ends: list[float] = []
        self._outage_horizon = 0.0  # random outages generated up to here [s]

    # ------------------------------------------------------------------ public API
    def send(self, t: float, data: bytes) -> None:
        """The sender writes ``data`` to its serial port at time ``t`` [s]."""
        self._advance(t)
        n = len(data)
        if n == 0:
            return
        self.stats.bytes_sent += n
        start = max(t, self._uart_free)
        bps = self.params.bytes_per_s
        limit = self.params.buffer_bytes
        for k in range(n):
            end = start + (k + 1) / bps
            self._char_arrives(end, data[k], t, limit)
        self._uart_free = start + n / bps

    def receive(self, t: float) -> bytes:
        """All bytes due by time ``t`` [s], in order, removed from the link."""
        self._advance(t)
        due = self._due
        if not self._open and (not due or due[0][0] > t + _EPS):  # most ticks: nothing arrives
            return b""
        if self._open and t >= self._last_char_end + self._ro_s:
            self._close(self._last_char_end + self._ro_s)
        out = bytearray()
        st = self.stats
        while due and due[0][0] <= t + _EPS:
            when, b, sent = due.popleft()
            out.append(b)
            lat = when - sent
            st.latency_sum_s += lat
            if lat > st.latency_max_s:
                st.latency_max_s = lat
        st.bytes_delivered += len(out)
        return bytes(out)

    def pending(self) -> int:
        """Bytes sent and neither delivered nor known lost yet."""
        st = self.stats
        return st.bytes_sent - st.bytes_delivered - st.bytes_lost

    def next_due(self) -> float | None:
        """Due time of the next scheduled byte [s], or None (bytes still being packetised are
        not scheduled until their packet closes)."""
        return self._due[0][0] if self._due else None

    # ------------------------------------------------------------------ internals
    def _advance(self, t: float) -> None:
        if t > self._now:
            self._now = t
        elif t < self._now - _EPS:
            raise LinkError(f"time went backwards: t={t} after t={self._now}; pass increasing t")

    def _char_arrives(self, end: float, byte: int, t_sent: float, limit: int | None) -> None:
        """A character finishes arriving at the XBee at ``end``."""
        if self._open and end - self._c >= self._last_char_end + self._ro_s:
            self._close(self._last_char_end + self._ro_s)  # line was silent for RO
        self._last_char_end = end
        svc = self._in_service
        while svc and svc[0][0] <= end:
            self._buffered -= svc.popleft()[1]
        if limit is not None and self._buffered + len(self._open) >= limit:
            self.stats.bytes_dropped_overflow += 1
            return
        self._open.append(byte)
        self._open_sent.append(t_sent)
        if len(self._open) >= self.params.packet_bytes or self._ro_s == 0.0:
            self._close(end)

    def _close(self, t_close: float) -> None:
        """The open packet becomes an RF packet at ``t_close`` [s]."""
        p = self.params
        data, sent = self._open, self._open_sent
        self._open, self._open_sent = bytearray(), []
        n = len(data)
        st = self.stats
        st.packets += 1
        air_start = max(t_close, self._rf_free)
        air_end = air_start + p.rf_overhead_s + n / p.rf_bytes_per_s
        self._rf_free = air_end
        self._in_service.append((air_end, n))
        self._buffered += n
        # Draw every enabled effect for every packet, so the streams stay aligned.
        lost = p.loss_prob > 0.0 and float(self._rng_loss.random()) < p.loss_prob
        jitter = float(self._rng_jitter.uniform(0.0, p.jitter_s)) if p.jitter_s > 0 else 0.0
        if self._in_outage(air_start):
            st.packets_lost += 1
            st.bytes_lost_outage += n
            return
        if lost:
            st.packets_lost += 1
            st.bytes_lost_loss += n
            return
        arrival = max(air_end + p.base_latency_s + jitter, self._last_arrival)
        self._last_arrival = arrival
        if p.bit_error_rate > 0.0:
            self._flip_bits(data)
        if p.output_pacing:
            out_start = max(arrival, self._dout_free)
            self._dout_free = out_start + n * self._c
            for j in range(n):
                self._due.append((out_start + (j + 1) * self._c, data[j], sent[j]))
        else:
            for j in range(n):
                self._due.append((arrival, data[j], sent[j]))

    def _flip_bits(self, data: bytearray) -> None:
        nbits = 8 * len(data)
        k = int(self._rng_ber.binomial(nbits, self.params.bit_error_rate))
        if k == 0:
            return
        for pos in self._rng_ber.choice(nbits, size=k, replace=False).tolist():
            data[pos >> 3] ^= 1 << (pos & 7)
        self.stats.bit_errors += k

    def _in_outage(self, s: float) -> bool:
        if any(a <= s < b for a, b in self.params.outages):
            return True
        p = self.params
        if p.outage_rate_hz <= 0.0 or s < 0.0:
            return False
        while self._outage_horizon <= s:
            a = self._outage_horizon + float(self._rng_outage.exponential(1.0 / p.outage_rate_hz))
            b = a + float(self._rng_outage.exponential(p.outage_mean_s))
            self._outage_starts.append(a)
            self._outage_ends.append(b)
            self._outage_horizon = b
        i = bisect.bisect_right(self._outage_starts, s) - 1
        return i >= 0 and s < self._outage_ends[i]


CASES: dict[str, LinkParams] = {
    **PRESETS,
    "lossy": replace(PRESETS["node-to-node"], loss_prob=0.2, bit_error_rate=1e-3),
    "outages": replace(
        PRESETS["node-to-node"],
        outages=((0.3, 0.5),),
        outage_rate_hz=2.0,
        outage_mean_s=0.05,
    ),
    "small-buffer": replace(PRESETS["node-to-node"], buffer_bytes=30, packet_bytes=20),
    "tiny-packets": replace(PRESETS["broadcast"], packet_bytes=5, jitter_s=0.02),
    "ro-0": replace(PRESETS["node-to-node"], packetization_chars=0.0),
    "ro-0.4": replace(PRESETS["node-to-node"], packetization_chars=0.4),
    "wire": replace(PRESETS["node-to-node"], output_pacing=False, buffer_bytes=None),
}


def _run(model: object, traffic: list[tuple[float, bytes]], ticks: list[float]) -> list[object]:
    got: list[object] = []
    sends = iter(traffic)
    nxt = next(sends, None)
    for t in ticks:
        while nxt is not None and nxt[0] <= t:
            model.send(nxt[0], nxt[1])  # type: ignore[attr-defined]
            nxt = next(sends, None)
        got.append((t, model.receive(t), model.next_due(), model.pending()))  # type: ignore[attr-defined]
    return got


def _traffic(seed: int, rate_hz: float, sizes: tuple[int, int]) -> list[tuple[float, bytes]]:
    r = np.random.default_rng(seed)
    out, t = [], 0.0
    while t < 2.0:
        t += float(r.exponential(1.0 / rate_hz))
        out.append((t, r.integers(0, 256, int(r.integers(*sizes))).astype(np.uint8).tobytes()))
    return out


def _same(params: LinkParams, traffic: list[tuple[float, bytes]], ticks: list[float]) -> None:
    fast = LinkModel(params, np.random.default_rng(11))
    ref = ReferenceLinkModel(params, np.random.default_rng(11))
    assert _run(fast, traffic, ticks) == _run(ref, traffic, ticks)
    assert fast.stats == ref.stats  # latency sums and maxima bit for bit
    for a, b in (
        (fast._rng_loss, ref._rng_loss),
        (fast._rng_jitter, ref._rng_jitter),
        (fast._rng_ber, ref._rng_ber),
        (fast._rng_outage, ref._rng_outage),
    ):
        assert a.bit_generator.state == b.bit_generator.state


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize(
    ("rate_hz", "sizes"), [(20.0, (16, 17)), (60.0, (1, 60)), (400.0, (1, 8)), (5.0, (80, 200))]
)
def test_one_step_paths_match_the_character_by_character_model(
    name: str, rate_hz: float, sizes: tuple[int, int]
) -> None:
    ticks = [k * 0.005 for k in range(1, 600)]  # the lockstep's 200 Hz
    _same(CASES[name], _traffic(len(name), rate_hz, sizes), ticks)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(0.0, 0.05), st.binary(min_size=0, max_size=100)),
        min_size=1,
        max_size=40,
    ),
    st.floats(1e-4, 0.02),
    st.sampled_from(sorted(CASES)),
)
def test_any_traffic_and_tick_rate_match(
    gaps: list[tuple[float, bytes]], dt: float, name: str
) -> None:
    traffic, t = [], 0.0
    for gap, data in gaps:
        t += gap
        traffic.append((t, data))
    ticks = [k * dt for k in range(1, int((t + 1.5) / dt) + 2)]
    _same(CASES[name], traffic, ticks)


def test_time_going_backwards_is_still_refused() -> None:
    m = LinkModel(PRESETS["node-to-node"], np.random.default_rng(0))
    m.receive(1.0)
    for call in (lambda: m.send(0.5, b"x"), lambda: m.receive(0.5)):
        with pytest.raises(LinkError, match="backwards"):
            call()
