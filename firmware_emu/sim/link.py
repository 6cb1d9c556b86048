"""One vehicle's radio link in lockstep: the same bytes as over a real port, in one process.

    Station message ─► ground encoder ─► uplink LinkModel ─► Firmware.receive (twin's parser)
    Firmware acks + telemetry ─► downlink LinkModel ─► ground decoder ─► acks, telemetry

The vehicle end is its onboard's byte side (`world.Onboard.comms`): the twin's `Firmware`, or
the flight ELF's radio UART (firmware_emu.hil.vehicle).

So lockstep results include quantisation (0.01° / 0.1 µs in v2, whole degrees in v1),
framing, baud pacing, latency, loss and bit errors. Pure: time is an argument.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.link.model import LinkModel
from firmware_emu.link.setup import LinkSetup
from firmware_emu.sim.onboard import Onboard, VehicleComms
from groundstation.protocol.codecs import codec_for
from groundstation.protocol.messages import Command, CommandAck, Setpoint, Telemetry


@dataclass
class LinkCounters:
    setpoints_sent: int = 0
    commands_sent: int = 0
    telemetry_received: int = 0
    acks_received: int = 0
    latencies_s: list[float] = field(default_factory=list)  # set point sent → applied


class LockstepLink:
    """Ground side, radio both ways and the vehicle's comms (its onboard's) for one vehicle."""

    def __init__(
        self, onboard: Onboard | Autopilot, setup: LinkSetup, rng: np.random.Generator
    ) -> None:
        """``onboard``: what flies the vehicle (its `comms`), or a bare twin `Autopilot`."""
        self.setup = setup
        params = setup.link_params()
        up_rng, down_rng = rng.spawn(2)
        self.uplink = LinkModel(params, up_rng)
        self.downlink = LinkModel(params, down_rng)
        fw_cfg = FirmwareConfig(protocol=setup.protocol, baud=params.baud)
        self.firmware: VehicleComms = (
            Firmware(onboard, fw_cfg) if isinstance(onboard, Autopilot) else onboard.comms(fw_cfg)
        )
        codec = codec_for(setup.protocol, "ground")
        self.encoder = codec.encoder
        self.decoder = codec.decoder
        self.counters = LinkCounters()
        self.last_telemetry: Telemetry | None = None
        self._sent_at: dict[int, float] = {}
        self._local_acks: list[CommandAck] = []
        self.last_rx = b""  # the firmware boundary of the last tick (for the fw/trace log)
        self.last_reply = b""

    def send(self, t: float, msg: Setpoint | Command) -> None:
        """The station writes a message to its port at time t."""
        if isinstance(msg, Command) and self.setup.protocol == "v1":
            # v1 has no command message (the thesis armed with the vehicle's own switch):
            # the command is applied out of band, as an operator at the vehicle would.
            if not isinstance(self.firmware, Firmware):
                raise TypeError("protocol v1 commands need the firmware twin")
            self._local_acks.append(self.firmware.autopilot.handle_command(t, msg))
            self.counters.commands_sent += 1
            return
        assert self.encoder is not None
        self.uplink.send(t, self.encoder.encode(msg))
        if isinstance(msg, Setpoint):
            self.counters.setpoints_sent += 1
            self._sent_at[msg.seq & 0xFF] = t
        else:
            self.counters.commands_sent += 1

    def tick(self, t: float) -> Sequence[CommandAck | Telemetry]:
        """Advance both directions to time t; returns what reached the station."""
        data = self.uplink.receive(t)
        fw = self.firmware
        reply = fw.receive(t, data) + fw.outgoing(t)
        self.last_rx, self.last_reply = data, reply
        if reply:
            self.downlink.send(t, reply)
        back = self.downlink.receive(t)
        out: list[CommandAck | Telemetry] = []
        if self._local_acks:
            out += self._local_acks
            self._local_acks.clear()
        if not back or self.decoder is None:
            return out
        for m in self.decoder.feed(back):
            if isinstance(m, Telemetry):
                self.counters.telemetry_received += 1
                self._note_latency(m)
                self.last_telemetry = m
                out.append(m)
            elif isinstance(m, CommandAck):
                self.counters.acks_received += 1
                out.append(m)
        return out

    def _note_latency(self, m: Telemetry) -> None:
        prev = self.last_telemetry
        if m.last_seq is None or m.last_seq_t is None:
            return
        if prev is not None and prev.last_seq == m.last_seq:
            return
        sent = self._sent_at.pop(m.last_seq & 0xFF, None)
        if sent is not None:
            # lockstep: the vehicle's clock is the station's clock
            self.counters.latencies_s.append(m.last_seq_t - sent)
