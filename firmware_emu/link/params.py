"""What one direction of the XBee link is (`LinkParams`: baud, buffer, packetisation, RF time,
latency, loss, bit errors, outages; the pipeline they parametrise is described in model.py) and
its presets (`PRESETS`: node-to-node, broadcast, perfect). Pure data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_emu.link.errors import LinkError


@dataclass(frozen=True)
class LinkParams:
    """One direction of a transparent-mode XBee link. Defaults: XBee hardware defaults at the
    thesis's 19200 baud with no added latency or loss (see the presets for flight settings).

    Sources: baud 19200 (thesis §4.2.2, chosen for a 10–20 Hz loop); RO = 3 character times and
    packetisation on RO or a full packet (Digi XBee ZigBee user guide, "Serial-to-RF
    packetization", RO command); 84-byte unicast payload (Digi KB "Maximum payload size");
    ~200-byte serial receive buffer (order of magnitude of Digi's small DIN buffers; assumed);
    RF at the 802.15.4 rate of 250 kbit/s with ~2 ms per packet for CSMA backoff, headers and the
    MAC acknowledgement (estimate).
    """

    baud: int = 19200  # serial rate, 8N1 [bit/s]; bytes/s = baud/10
    base_latency_s: float = 0.0  # fixed latency after the packet's air time [s]
    jitter_s: float = 0.0  # extra latency ~ U(0, jitter_s) per RF packet [s]
    loss_prob: float = 0.0  # probability an RF packet is lost [-]
    bit_error_rate: float = 0.0  # probability a delivered bit is flipped [-]
    outages: tuple[tuple[float, float], ...] = ()  # windows [t_start, t_end) of no link [s]
    outage_rate_hz: float = 0.0  # random outages: rate of outage starts [1/s]; 0 = none
    outage_mean_s: float = 0.0  # random outages: mean duration [s]
    packetization_chars: float = 3.0  # RO: silence that ends a packet [character times]
    packet_bytes: int = 84  # largest RF payload [bytes]
    rf_bytes_per_s: float = 250e3 / 8  # over-the-air payload rate [bytes/s]; inf = instant
    rf_overhead_s: float = 0.002  # radio busy time per packet beyond the payload [s]
    buffer_bytes: int | None = 200  # serial receive buffer [bytes]; None = unlimited
    output_pacing: bool = True  # far XBee re-serialises at the baud rate (False: a wire)

    def __post_init__(self) -> None:
        if self.baud <= 0:
            raise LinkError(f"baud must be positive, got {self.baud}")
        if self.base_latency_s < 0 or self.jitter_s < 0:
            raise LinkError("latency and jitter must be >= 0 s")
        for name in ("loss_prob", "bit_error_rate"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise LinkError(f"{name} must be in [0, 1], got {v}")
        for a, b in self.outages:
            if not b >= a:
                raise LinkError(f"outage window ({a}, {b}) must have t_end >= t_start")
        if self.outage_rate_hz < 0 or self.outage_mean_s < 0:
            raise LinkError("outage rate and mean duration must be >= 0")
        if self.outage_rate_hz > 0 and self.outage_mean_s <= 0:
            raise LinkError("random outages need outage_mean_s > 0")
        if self.packetization_chars < 0 or self.packet_bytes < 1:
            raise LinkError("packetization_chars must be >= 0 and packet_bytes >= 1")
        if self.rf_bytes_per_s <= 0 or self.rf_overhead_s < 0:
            raise LinkError("rf_bytes_per_s must be > 0 and rf_overhead_s >= 0")
        if self.buffer_bytes is not None and self.buffer_bytes < 1:
            raise LinkError("buffer_bytes must be >= 1 or None")

    @property
    def bytes_per_s(self) -> float:
        """Serial byte rate for 8N1 framing (start + 8 data + stop bits) [bytes/s]."""
        return self.baud / 10.0

    @property
    def char_s(self) -> float:
        """One character time on the serial line [s]."""
        return 10.0 / self.baud


def node_to_node(baud: int = 19200) -> LinkParams:
    """XBee pair in node-to-node (unicast) mode, as flown in the thesis.

    Latency 5–8 ms after the air time (uniform): the thesis says node-to-node "eliminates" the
    broadcast latency, so a few ms of firmware and radio processing. No loss: unicast is
    acknowledged and retried by the MAC, and the thesis found packet loss "not a current system
    constraint". End to end a 16-byte frame still takes ~25 ms, mostly serial time.
    """
    return LinkParams(baud=baud, base_latency_s=0.005, jitter_s=0.003)


def broadcast(baud: int = 19200) -> LinkParams:
    """XBee pair in broadcast mode: 0.6–1.4 s latency (uniform, mean 1.0 s for sparse packets),
    the thesis's "variable, but generally on the order of approximately 1 second". 1 % loss:
    broadcasts have no end-to-end acknowledgement or retry (assumed value). 92-byte payload."""
    return LinkParams(baud=baud, base_latency_s=0.6, jitter_s=0.8, loss_prob=0.01, packet_bytes=92)


def perfect(baud: int = 19200) -> LinkParams:
    """A serial cable at the same baud: one UART hop, byte k of a write at ``t`` arrives at
    ``t + (k+1)/bytes_per_s``; no packetisation, no radio, no buffer limit, no loss."""
    return LinkParams(
        baud=baud,
        packetization_chars=0.0,
        packet_bytes=1,
        rf_bytes_per_s=math.inf,
        rf_overhead_s=0.0,
        buffer_bytes=None,
        output_pacing=False,
    )


PRESETS: dict[str, LinkParams] = {
    "node-to-node": node_to_node(),
    "broadcast": broadcast(),
    "perfect": perfect(),
}
