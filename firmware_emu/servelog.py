"""The emulator server's log: everything `SimLog` records plus raw serial bytes and counters."""

from __future__ import annotations

from typing import Any

from firmware_emu.firmware import Firmware
from firmware_emu.imu import ImuSample
from firmware_emu.replay import setup_payload, trace_payload
from firmware_emu.simlog import SimLog, ns
from groundstation.protocol.counters import ParserCounters


class ServeLog(SimLog):
    def raw(self, t: float, name: str, direction: str, data: bytes) -> None:
        """Bytes read from (``rx``) or written to (``tx``) a vehicle's port."""
        topic = self.topics(name).serial_rx if direction == "rx" else self.topics(name).serial_tx
        self.writer.write(topic, ns(t), {"t": t, "n": len(data), "hex": data.hex()})

    def link_stats(
        self,
        t: float,
        name: str,
        parser: ParserCounters,
        uplink: Any,
        downlink: Any,
        port_dropped: int,
    ) -> None:
        """Parser error counters and both link directions' statistics."""
        self.writer.write(
            self.topics(name).link,
            ns(t),
            {
                "bytes_rx": int(uplink.bytes_delivered),
                "bytes_tx": int(downlink.bytes_sent),
                "frames_ok": parser.frames_ok,
                "frames_bad": parser.frames_bad,
                "parser": {k: v for k, v in vars(parser).items()},
                "uplink_lost_bytes": int(uplink.bytes_lost),
                "downlink_lost_bytes": int(downlink.bytes_lost),
                "uplink_latency_mean_s": float(uplink.latency_mean_s),
                "port_dropped_bytes": port_dropped,
            },
        )

    def fw_setup(self, t: float, name: str, fw: Firmware) -> None:
        """How the firmware twin was built (for `firmware-emu replay`)."""
        self.writer.write(self.topics(name).fw_config, ns(t), setup_payload(name, fw))

    def fw_trace(
        self, t: float, name: str, rx: bytes, reply: bytes, imu: ImuSample | None, pulses: Any
    ) -> None:
        """The firmware boundary of one tick: bytes in (after the link model), IMU in, out."""
        self.writer.write(self.topics(name).fw_trace, ns(t), trace_payload(t, rx, reply, imu,
                                                                           pulses))  # fmt: skip
