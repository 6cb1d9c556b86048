"""The firmware twin's communication layer: bytes in, autopilot, bytes out. Pure.

This is the board-level loop of the firmware (what `stabilizer.c` is to crazyflie) minus the
sensor read and motor write, which the world does: received bytes go through the protocol's
streaming decoder into `Autopilot.feed` (the byte seam), acknowledgements come back, and
telemetry (10 Hz) and heartbeats (1 Hz) are produced on the vehicle's own clock. Protocol v1
is set-point only (the thesis's format has no downlink), so a v1 vehicle sends nothing back.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from firmware_emu.autopilot import Autopilot
from groundstation.protocol import v1, v2
from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.messages import (
    CommandAck,
    Failsafe,
    Heartbeat,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import V2Decoder, vehicle_decoder

PROTOCOLS = ("v1", "v2")


@dataclass(frozen=True)
class FirmwareConfig:
    protocol: str = "v2"  # "v1" (thesis, set points only) or "v2"
    telemetry_rate_hz: float = 10.0
    heartbeat_rate_hz: float = 1.0


class _HeartbeatTap:
    """Decoder adapter: heartbeats are the board's business, the rest goes to the autopilot."""

    def __init__(self, inner: V2Decoder | v1.V1Decoder) -> None:
        self.inner = inner
        self.last_heartbeat: Heartbeat | None = None
        self.heartbeats = 0

    def feed(self, data: bytes) -> Sequence[object]:
        out = []
        for m in self.inner.feed(data):
            if isinstance(m, Heartbeat):
                self.last_heartbeat = m
                self.heartbeats += 1
            else:
                out.append(m)
        return out


class _V2AckEncoder:
    def encode(self, message: CommandAck) -> bytes:
        return v2.encode(message)


class Firmware:
    """One vehicle's comms: parser → autopilot → acks, telemetry, heartbeats."""

    def __init__(self, autopilot: Autopilot, config: FirmwareConfig | None = None) -> None:
        self.config = config or FirmwareConfig()
        if self.config.protocol not in PROTOCOLS:
            raise ValueError(f"protocol must be one of {PROTOCOLS}, got {self.config.protocol!r}")
        self.autopilot = autopilot
        inner: V2Decoder | v1.V1Decoder = (
            vehicle_decoder() if self.config.protocol == "v2" else v1.V1Decoder()
        )
        self.decoder = inner
        self.tap = _HeartbeatTap(inner)
        autopilot.decoder = self.tap
        autopilot.encoder = _V2AckEncoder() if self.config.protocol == "v2" else None
        self._next_tlm = autopilot.t_boot
        self._next_hb = autopilot.t_boot
        self._tlm_seq = 0
        self._hb_seq = 0
        self._loop_window: list[tuple[float, int]] = []

    @property
    def counters(self) -> ParserCounters:
        return self.decoder.counters

    def receive(self, t: float, data: bytes) -> bytes:
        """Bytes from the radio at time t; returns reply bytes (acknowledgements)."""
        if not data:
            return b""
        return b"".join(self.autopilot.feed(t, data))

    def telemetry(self, t: float) -> Telemetry:
        """A telemetry snapshot of the autopilot and the link counters at time t."""
        s = self.autopilot.status(t)
        c = self.decoder.counters
        pulses = tuple(s.pulses_us[:4]) + (0.0,) * max(0, 4 - len(s.pulses_us))
        return Telemetry(
            t=t,
            mode=VehicleMode[s.mode.name],
            led_on=s.led_on,
            calibration_remaining_s=s.calibration_remaining_s,
            armed=s.armed,
            failsafe=Failsafe[s.failsafe_stage.name],
            attitude=s.attitude,
            rates=s.rates,
            pulses_us=(pulses[0], pulses[1], pulses[2], pulses[3]),
            loop_rate_hz=self._loop_rate(t, s.loop_count),
            frames_good=c.frames_ok,
            frames_bad=c.frames_bad,
            bytes_skipped=c.bytes_skipped,
            last_seq=s.last_seq,
            last_seq_t=s.last_seq_t,
            seq=self._tlm_seq,
        )

    def _loop_rate(self, t: float, loops: int) -> float:
        w = self._loop_window
        w.append((t, loops))
        while len(w) > 2 and t - w[0][0] > 1.0:
            w.pop(0)
        dt = t - w[0][0]
        return (loops - w[0][1]) / dt if dt > 0 else 0.0

    def outgoing(self, t: float) -> bytes:
        """Telemetry and heartbeats due at time t (v2 only), as bytes for the radio."""
        if self.config.protocol != "v2":
            return b""
        out = b""
        if t >= self._next_tlm - 1e-9:
            self._next_tlm += 1.0 / self.config.telemetry_rate_hz
            if self._next_tlm <= t:  # fell behind (a stall): skip, do not burst
                self._next_tlm = t + 1.0 / self.config.telemetry_rate_hz
            out += v2.encode(self.telemetry(t))
            self._tlm_seq = (self._tlm_seq + 1) & 0xFFFF
        if t >= self._next_hb - 1e-9:
            self._next_hb = max(self._next_hb + 1.0 / self.config.heartbeat_rate_hz, t)
            out += v2.encode(Heartbeat(uptime_s=t - self.autopilot.t_boot, seq=self._hb_seq))
            self._hb_seq = (self._hb_seq + 1) & 0xFFFF
        return out
