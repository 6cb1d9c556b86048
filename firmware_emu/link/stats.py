"""The counters of one link direction (`LinkStats`): bytes sent, delivered, lost and why,
packets, bit errors, latency."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class LinkStats:
    """Counters of one link direction. Latency is per delivered byte, from the ``send`` time."""

    bytes_sent: int = 0
    bytes_delivered: int = 0
    bytes_lost_loss: int = 0  # in RF packets lost at random
    bytes_lost_outage: int = 0  # in RF packets sent during an outage
    bytes_dropped_overflow: int = 0  # arrived at a full serial receive buffer
    bit_errors: int = 0  # bits flipped in scheduled bytes
    packets: int = 0  # RF packets formed
    packets_lost: int = 0  # to loss or outage
    latency_sum_s: float = 0.0  # [s]
    latency_max_s: float = 0.0  # [s]

    @property
    def latency_mean_s(self) -> float:
        """Mean latency of delivered bytes [s]; NaN before the first delivery."""
        if self.bytes_delivered == 0:
            return math.nan
        return self.latency_sum_s / self.bytes_delivered

    @property
    def bytes_lost(self) -> int:
        """All bytes that will never be delivered."""
        return self.bytes_lost_loss + self.bytes_lost_outage + self.bytes_dropped_overflow
