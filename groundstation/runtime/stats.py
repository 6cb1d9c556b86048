"""Measurements the runtime keeps, pure (time is an argument): loop period error, rates,
remote-clock mapping and set point → applied latency from sequence numbers echoed in telemetry,
and `Ring`, the fixed window the loops' timing samples are kept in.

Latency. The vehicle reports, in each telemetry frame sent at its time τ, the seq of the last
set point it applied and when (`last_seq`, `last_seq_t`, vehicle clock). With the vehicle clock
v = local + θ, a frame received at local time r satisfies r = τ − θ + D (D: downlink transit).
The lower envelope min(r − τ) over a sliding window is −θ + D_min, so the set point sent at
local time s and applied at vehicle time a took

    L = (a + min(r − τ) − D_min) − s.

D_min is not observable without a round trip; `downlink_floor_s` models it as the telemetry
frame's serial time (twice, for an XBee pair in transparent mode, which stores a packet before
forwarding it, plus the 3-character packetisation gap). What the model leaves out (RF time,
a few ms of radio latency, the reader's wake-up) makes L an over-estimate by about that much.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from groundstation.mocap.clock import ClockMapper


class Ring:
    """The newest `n` floats in a fixed numpy buffer. A long run's timing windows do not grow
    with it: a deque of Python floats costs ~32 B and one allocation a sample, this 8 B and
    none (pages are touched as they fill). Order is not kept (percentiles and max need none)."""

    def __init__(self, n: int) -> None:
        if n < 1:
            raise ValueError("a ring holds at least one sample")
        self._a = np.empty(n)
        self._i = 0
        self.count = 0  # samples ever added

    def add(self, x: float) -> None:
        self._a[self._i] = x
        self._i = (self._i + 1) % len(self._a)
        self.count += 1

    def __len__(self) -> int:
        return min(self.count, len(self._a))

    @property
    def capacity(self) -> int:
        return len(self._a)

    def values(self) -> np.ndarray:
        """The samples held (the newest `capacity`), a view."""
        return self._a[: len(self)]

    def percentile(self, q: float) -> float | None:
        return float(np.percentile(self.values(), q)) if len(self) else None

    def max(self) -> float | None:
        return float(self.values().max()) if len(self) else None


class PeriodStats:
    """|period − nominal| of a periodic loop from its tick times, as a fixed-bin histogram
    (bounded memory for hour-long runs): percentiles to within `bin_s`."""

    def __init__(self, period_s: float, bin_s: float = 1e-5, max_s: float = 0.5) -> None:
        self.period_s = period_s
        self.bin_s = bin_s
        self.hist = np.zeros(int(max_s / bin_s) + 1, dtype=np.int64)
        self.count = 0
        self.max_s = 0.0
        self.max_t: float | None = None  # when the largest error happened [s]
        self.overruns = 0  # periods longer than twice nominal
        self._last: float | None = None

    def tick(self, t: float) -> float | None:
        """Record a tick at t [s]; returns this period's error [s] (None for the first)."""
        last, self._last = self._last, t
        if last is None:
            return None
        err = abs((t - last) - self.period_s)
        self.hist[min(int(err / self.bin_s), len(self.hist) - 1)] += 1
        self.count += 1
        if err > self.max_s:
            self.max_s, self.max_t = err, t
        if t - last > 2.0 * self.period_s:
            self.overruns += 1
        return err

    def percentile(self, q: float) -> float | None:
        """q-th percentile [s] (upper edge of its bin), None before two ticks."""
        if self.count == 0:
            return None
        k = math.ceil(q / 100.0 * self.count)
        i = int(np.searchsorted(np.cumsum(self.hist), max(k, 1)))
        return min((i + 1) * self.bin_s, self.max_s)


class RateMeter:
    """Events (and their sizes) per second over a sliding window."""

    def __init__(self, window_s: float = 2.0) -> None:
        self.window_s = window_s
        self._q: deque[tuple[float, int]] = deque()
        self._sum = 0
        self.total = 0

    def add(self, t: float, n: int = 1) -> None:
        self._q.append((t, n))
        self._sum += n
        self.total += n
        self._trim(t)

    def _trim(self, t: float) -> None:
        while self._q and self._q[0][0] <= t - self.window_s:
            self._sum -= self._q.popleft()[1]

    def rate(self, t: float) -> float:
        self._trim(t)
        return self._sum / self.window_s


def downlink_floor_s(frame_bytes: int, baud: int, radio: str = "xbee") -> float:
    """Least time a frame of `frame_bytes` takes from the vehicle's UART to ours [s] (8N1)."""
    char = 10.0 / baud
    if radio == "xbee":  # in on DIN, RO gap (3 chars), out on DOUT after the packet arrived
        return (2 * frame_bytes + 3) * char
    return frame_bytes * char


@dataclass(frozen=True)
class LatencySample:
    seq: int
    sent_t: float  # local [s]
    applied_t: float  # local estimate [s]

    @property
    def latency_s(self) -> float:
        return self.applied_t - self.sent_t


class LatencyTracker:
    """Set point sent → applied, matching the seq echoed in telemetry with our send times.

    `seq_mask` is the seq range the wire carries (v2: 8 bits). Send times older than
    `max_age_s` are forgotten, so a wrapped seq is never matched with a stale send.
    """

    def __init__(
        self,
        floor_s: float,
        seq_mask: int = 0xFF,
        window: int = 600,
        max_age_s: float = 2.0,
        clock: ClockMapper | None = None,
    ) -> None:
        self.floor_s = floor_s
        self.seq_mask = seq_mask
        self.max_age_s = max_age_s
        self.clock = clock or ClockMapper()
        self._sent: dict[int, float] = {}
        self._samples: deque[float] = deque(maxlen=window)
        self._last_applied: tuple[int, float] | None = None
        self.matched = 0
        self.unmatched = 0

    def reset(self) -> None:
        self.clock.reset()
        self._sent.clear()
        self._samples.clear()
        self._last_applied = None

    def sent(self, t: float, seq: int) -> None:
        self._sent[seq & self.seq_mask] = t

    def telemetry(
        self, t_rx: float, t_vehicle: float, last_seq: int | None, last_seq_t: float | None
    ) -> LatencySample | None:
        """Fold in a telemetry frame received at local t_rx; a new sample if it names a newly
        applied set point we sent."""
        self.clock.observe(t_rx, t_vehicle)
        if last_seq is None or last_seq_t is None:
            return None
        key = (last_seq & self.seq_mask, last_seq_t)
        if key == self._last_applied:
            return None
        self._last_applied = key
        sent = self._sent.get(key[0])
        if sent is None or t_rx - sent > self.max_age_s:
            self.unmatched += 1
            return None
        applied = last_seq_t + self.clock.offset() - self.floor_s
        sample = LatencySample(key[0], sent, applied)
        self._samples.append(sample.latency_s)
        self.matched += 1
        return sample

    def percentiles(self) -> tuple[float | None, float | None]:
        """(p50, p99) of the recent samples [s]."""
        if not self._samples:
            return None, None
        a = np.fromiter(self._samples, dtype=float)
        return float(np.percentile(a, 50)), float(np.percentile(a, 99))
