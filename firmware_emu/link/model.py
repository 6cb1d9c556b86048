"""One direction of the XBee Series 2 serial radio link (THESIS-NOTES §3, §4.2.2 of the thesis).

Pure core: time ``t`` [s] is an argument, randomness comes from an injected, seeded
``numpy.random.Generator``; no clock, no I/O. A bidirectional link is two ``LinkModel`` objects.

Pipeline of one byte (each stage is a parameter of ``LinkParams``):

1. **Sender UART → XBee DIN** at 8N1, ``bytes_per_s = baud/10``: bytes written at ``t`` finish
   arriving one character time ``c = 1/bytes_per_s`` apart, after any bytes still queued. The
   host-side queue (OS buffer) is unbounded.
2. **Serial receive buffer** (``buffer_bytes``, ~200 B): holds bytes until their RF packet has
   been sent over the air. A byte arriving at a full buffer is dropped and counted (the thesis ran
   without flow control, so nothing throttles the sender).
3. **Packetisation** (transparent mode): the bytes collected so far become one RF packet when the
   line has been silent for ``RO`` character times after the last character (default RO = 3), or
   when ``packet_bytes`` bytes are collected (84 B: ZigBee unicast payload without encryption; 92 B
   for broadcasts, Digi knowledge base "Maximum payload size"). RO = 0: every byte is a packet.
4. **RF**: packets are sent one after another; a packet occupies the radio for
   ``rf_overhead_s + n/rf_bytes_per_s`` (it stays in the buffer meanwhile). The packet is lost if
   its air time starts inside an outage window, or with probability ``loss_prob``.
5. **Latency**: the packet reaches the far XBee ``base_latency_s + U(0, jitter_s)`` after its air
   time ends. Jitter is *uniform*: the thesis gives only a range ("variable, generally on the order
   of approximately 1 second" for broadcast); a bounded uniform is the least-assuming law for a
   known range and keeps the maximum latency a hard bound. A serial link never reorders bytes,
   so each packet arrives no earlier than the previous one: ``arrival = max(sampled, previous)``.
   With packets closer together than the jitter range this biases the observed latency towards
   the top of the range (the max of overlapping samples); tests measure it.
6. **Bit errors**: each delivered bit flips independently with probability ``bit_error_rate``
   (UART-side corruption; the 802.15.4 frame check sequence turns RF corruption into packet loss,
   so the XBee presets use 0).
7. **Far XBee DOUT → receiver UART** (``output_pacing``): the packet's bytes leave one character
   time apart after any bytes still going out. Store-and-forward therefore adds about one packet of
   serial time to a continuous stream. The serial transmit buffer is not limited here.

Random outages (optional): an alternating renewal process from ``t = 0``: link-up periods are
exponential with mean ``1/outage_rate_hz``, outages exponential with mean ``outage_mean_s``.
Listed ``outages`` windows ``[t_start, t_end)`` apply as well. Both act on the RF air time of a
packet; with node-to-node latencies that is a few ms after the bytes were written.

Not modelled: half-duplex sharing of the radio between the two directions, MAC retries and route
discovery delays (folded into ``rf_overhead_s`` and the latency), serial transmit buffer overflow.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import replace
from typing import Any

import numpy as np

from firmware_emu.link.errors import LinkError
from firmware_emu.link.params import LinkParams
from firmware_emu.link.stats import LinkStats

_EPS = 1e-9  # tolerance when comparing a due time with ``t`` [s]
_BATCH_T_MAX = 1e6  # [s]: below it a few ulp of t stay far under half a character time


class LinkModel:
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
        # `send` may take a write's characters in one step when no RO gap can open between
        # two of them (RO of at least half a character: consecutive characters are one
        # character time apart, up to a few ulp of t) and none of them fills a packet or the
        # buffer (checked per write); otherwise it goes character by character
        self._batch = self._ro_s >= 0.5 * self._c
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
        # delivered packets, in order: [due times [s], bytes, send times [s], next byte]
        self._due: deque[list[Any]] = deque()
        self._next_t = math.inf  # due time of the first byte in ``_due`` (inf: none) [s]
        self._outage_starts: list[float] = []
        self._outage_ends: list[float] = []
        self._outage_horizon = 0.0  # random outages generated up to here [s]

    # ------------------------------------------------------------------ public API
    def send(self, t: float, data: bytes) -> None:
        """The sender writes ``data`` to its serial port at time ``t`` [s]."""
        if t > self._now:
            self._now = t
        elif t < self._now - _EPS:
            self._advance(t)  # raises
        n = len(data)
        if n == 0:
            return
        self.stats.bytes_sent += n
        start = max(t, self._uart_free)
        bps = self.params.bytes_per_s
        limit = self.params.buffer_bytes
        held = len(self._open) + n  # bytes in the open packet after the last character
        if (
            self._batch
            and held < self.params.packet_bytes
            and (limit is None or self._buffered + held <= limit)
            and start < _BATCH_T_MAX
        ):
            # what `_char_arrives` does for each character, in one step: only the first may
            # find the line silent for RO; none is dropped or closes a packet; the buffer's
            # packets sent by the last one's end leave it (its occupancy only matters for
            # drops, and none can happen here)
            if self._open and start + 1 / bps - self._c >= self._last_char_end + self._ro_s:
                self._close(self._last_char_end + self._ro_s)
            end = start + n / bps  # = start + (k + 1) / bps for the last k
            self._last_char_end = end
            svc = self._in_service
            while svc and svc[0][0] <= end:
                self._buffered -= svc.popleft()[1]
            self._open += data
            self._open_sent += [t] * n
        else:
            for k in range(n):
                self._char_arrives(start + (k + 1) / bps, data[k], t, limit)
        self._uart_free = start + n / bps

    def receive(self, t: float) -> bytes:
        """All bytes due by time ``t`` [s], in order, removed from the link."""
        if t > self._now:
            self._now = t
        elif t < self._now - _EPS:
            self._advance(t)  # raises
        lim = t + _EPS
        if self._open:
            if t >= self._last_char_end + self._ro_s:
                self._close(self._last_char_end + self._ro_s)
        elif self._next_t > lim:  # most ticks: nothing arrives
            return b""
        if self._next_t > lim:
            return b""
        due = self._due
        out = bytearray()
        st = self.stats
        lat_sum, lat_max = st.latency_sum_s, st.latency_max_s
        while due:
            pk = due[0]
            whens, i = pk[0], pk[3]
            if whens[i] > lim:
                break
            k = bisect.bisect_right(whens, lim, i)  # due times rise within a packet
            out += pk[1][i:k]
            for when, sent in zip(whens[i:k], pk[2][i:k], strict=True):
                lat = when - sent
                lat_sum += lat
                if lat > lat_max:
                    lat_max = lat
            if k < len(whens):
                pk[3] = k
                break
            due.popleft()
        self._next_t = due[0][0][due[0][3]] if due else math.inf
        st.latency_sum_s, st.latency_max_s = lat_sum, lat_max
        st.bytes_delivered += len(out)
        return bytes(out)

    def pending(self) -> int:
        """Bytes sent and neither delivered nor known lost yet."""
        st = self.stats
        return st.bytes_sent - st.bytes_delivered - st.bytes_lost

    def next_due(self) -> float | None:
        """Due time of the next scheduled byte [s], or None (bytes still being packetised are
        not scheduled until their packet closes)."""
        return self._next_t if self._due else None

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
            c = self._c
            self._dout_free = out_start + n * c
            whens = [out_start + (j + 1) * c for j in range(n)]
        else:
            whens = [arrival] * n
        if not self._due:
            self._next_t = whens[0]
        self._due.append([whens, bytes(data), sent, 0])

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


def random_outage_windows(
    params: LinkParams, rng: np.random.Generator, t_end: float
) -> list[tuple[float, float]]:
    """The random outage windows a ``LinkModel(params, rng)`` would use up to ``t_end`` [s]
    (same spawn order), for plots and tests."""
    model = LinkModel(replace(params, outages=()), rng)
    model._in_outage(t_end)
    return list(zip(model._outage_starts, model._outage_ends, strict=True))
