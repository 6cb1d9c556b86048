"""The firmware twin's communication layer: bytes in, autopilot, bytes out. Pure.

This is the board-level loop of the firmware (what `stabilizer.c` is to crazyflie) minus the
sensor read and motor write, which the world does: received bytes go through the protocol's
streaming decoder into `Autopilot.feed` (the byte seam), acknowledgements come back, and
telemetry (10 Hz) and heartbeats (1 Hz) are produced on the vehicle's own clock. Protocol v1
is set-point only (the thesis's format has no downlink), so a v1 vehicle sends nothing back.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from firmware_emu.autopilot.autopilot import Autopilot
from groundstation.protocol import v1, v2
from groundstation.protocol.auth import Verifier
from groundstation.protocol.codecs import vehicle_encoder
from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.messages import Heartbeat, ResetCause, Telemetry
from groundstation.protocol.parser import V2Decoder, vehicle_decoder
from groundstation.protocol.telemetry import TelemetryBuilder

PROTOCOLS = ("v1", "v2")


@dataclass(frozen=True)
class FirmwareConfig:
    protocol: str = "v2"  # "v1" (thesis, set points only) or "v2"
    telemetry_rate_hz: float = 10.0
    heartbeat_rate_hz: float = 1.0
    baud: int = 19200  # serial rate, for the idle-line timeout [bit/s]
    idle_chars: float = 3.0  # silence that ends a frame attempt [character times] (XBee RO)
    reset_cause: ResetCause = ResetCause.POWER_ON  # what reset the MCU before this boot
    #   (the C board reads MCUSR at boot: board/watchdog.h); telemetry carries it
    radio_key: bytes | None = field(default=None, repr=False)  # v2: authenticated frames only
    #   (groundstation.protocol.auth; the C board reads it from EEPROM); None: unauthenticated
    counter_floor: int = 0  # the lowest frame counter that is still stale at boot (provisioned)


class _HeartbeatTap:
    """Decoder adapter: heartbeats are the board's business, the rest goes to the autopilot.

    With ``flush_next`` set, the decoder is also flushed after the bytes are fed (the line
    went idle), so a frame hiding behind a truncated one is not held back.
    """

    def __init__(self, inner: V2Decoder | v1.V1Decoder) -> None:
        self.inner = inner
        self.last_heartbeat: Heartbeat | None = None
        self.heartbeats = 0
        self.flush_next = False

    def feed(self, data: bytes) -> Sequence[object]:
        msgs = list(self.inner.feed(data))
        if not msgs and not self.flush_next:  # most ticks: part of a frame, or nothing
            return msgs
        out = []
        if self.flush_next:
            self.flush_next = False
            msgs += self.inner.flush()
        for m in msgs:
            if isinstance(m, Heartbeat):
                self.last_heartbeat = m
                self.heartbeats += 1
            else:
                out.append(m)
        return out


class Firmware:
    """One vehicle's comms: parser → autopilot → acks, telemetry, heartbeats."""

    def __init__(self, autopilot: Autopilot, config: FirmwareConfig | None = None) -> None:
        self.config = config or FirmwareConfig()
        if self.config.protocol not in PROTOCOLS:
            raise ValueError(f"protocol must be one of {PROTOCOLS}, got {self.config.protocol!r}")
        self.autopilot = autopilot
        key = self.config.radio_key
        if key is not None and self.config.protocol != "v2":
            raise ValueError("authenticated frames (radio_key) need protocol v2")
        auth = None if key is None else Verifier(key, self.config.counter_floor)
        inner: V2Decoder | v1.V1Decoder = (
            vehicle_decoder(auth) if self.config.protocol == "v2" else v1.V1Decoder()
        )
        self.decoder = inner
        self.tap = _HeartbeatTap(inner)
        autopilot.decoder = self.tap
        autopilot.encoder = vehicle_encoder() if self.config.protocol == "v2" else None
        self._telemetry = TelemetryBuilder(self.config.reset_cause)
        self._next_tlm = autopilot.t_boot
        self._next_hb = autopilot.t_boot
        self._hb_seq = 0
        self._last_rx: float | None = None
        self._idle_s = self.config.idle_chars * 10.0 / self.config.baud
        self._v2 = self.config.protocol == "v2"

    @property
    def counters(self) -> ParserCounters:
        return self.decoder.counters

    def receive(self, t: float, data: bytes) -> bytes:
        """Bytes from the radio at time t (call every tick, also with none); returns the reply
        bytes (acknowledgements). After ``idle_chars`` of silence a partial frame is dropped."""
        if data:
            self._last_rx = t
        elif self._last_rx is None or t - self._last_rx < self._idle_s or not self.decoder.pending:
            return b""
        else:
            self._last_rx = None
            self.tap.flush_next = True
        return b"".join(self.autopilot.feed(t, data))

    def telemetry(self, t: float) -> Telemetry:
        """A telemetry snapshot of the autopilot and the link counters at time t."""
        return self._telemetry.build(t, self.autopilot.status(t), self.decoder.counters)

    def outgoing(self, t: float) -> bytes:
        """Telemetry and heartbeats due at time t (v2 only), as bytes for the radio."""
        if not self._v2:
            return b""
        out = b""
        if t >= self._next_tlm - 1e-9:
            self._next_tlm += 1.0 / self.config.telemetry_rate_hz
            if self._next_tlm <= t:  # fell behind (a stall): skip, do not burst
                self._next_tlm = t + 1.0 / self.config.telemetry_rate_hz
            out += v2.encode(self.telemetry(t))
        if t >= self._next_hb - 1e-9:
            self._next_hb = max(self._next_hb + 1.0 / self.config.heartbeat_rate_hz, t)
            out += v2.encode(Heartbeat(uptime_s=t - self.autopilot.t_boot, seq=self._hb_seq))
            self._hb_seq = (self._hb_seq + 1) & 0xFFFF
        return out
