"""The emulator server's log: everything `SimLog` records plus raw serial bytes and counters."""

from __future__ import annotations

from typing import Any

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
