"""The emulator server's log: everything `SimLog` records plus raw serial bytes and counters.

Real time: the serve loop runs at 200 Hz, and ending an MCAP chunk (zstd plus the per-message
index, built in Python) costs 1–2 ms on an idle machine and up to ~6 ms on a loaded one, every
flush interval. Inside a tick that was the loop's late tick. So the chunk timer here reads a
clock the loop sets only at the end of a tick (`tick_done`): a write never ends a chunk, the
flush runs in the tick's slack (and waits for a tick with enough of it, at most
`FLUSH_DEFER_MAX_S`), and the bytes go to disk on a background thread
(`groundstation.mcaplog.bgfile.BackgroundFile`). A clean stop loses nothing (close drains the
queue); a crash loses the chunk in progress: at most the flush interval
(`REALTIME_FLUSH_INTERVAL_S`, 0.15 s), the deferral and a tick, ≤ 0.21 s.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO, Any, cast

from firmware_emu.sim.log import SimLog
from groundstation.mcaplog.bgfile import BackgroundFile
from groundstation.mcaplog.payloads import log_time_ns
from groundstation.mcaplog.writer import REALTIME_FLUSH_INTERVAL_S
from groundstation.protocol.counters import ParserCounters

FLUSH_SLACK_S = 0.002  # a tick with less slack than this left does not end a chunk ...
FLUSH_DEFER_MAX_S = 0.05  # ... unless the flush is this much overdue
CHUNK_SIZE = 16 * 1024 * 1024  # the timer ends chunks, never a write (~130 kB/s a vehicle)


class ServeLog(SimLog):
    def __init__(self, path: Path, metadata: dict[str, str] | None = None) -> None:
        self._flush_clock = 0.0  # [s] monotonic; only tick_done moves it
        self._flushed_at = 0.0
        super().__init__(
            path,
            metadata,
            clock=lambda: self._flush_clock,
            opener=lambda p: cast(IO[bytes], BackgroundFile(p)),
            chunk_size=CHUNK_SIZE,
            flush_interval_s=REALTIME_FLUSH_INTERVAL_S,
        )

    def tick_done(self, now: float, slack_s: float) -> bool:
        """The loop finished a tick at ``now`` (monotonic [s]) with ``slack_s`` left to its
        next deadline: end the chunk here if the flush interval has passed and the slack allows
        (or it is overdue by `FLUSH_DEFER_MAX_S`). True if it ended one."""
        overdue = now - self._flushed_at >= REALTIME_FLUSH_INTERVAL_S + FLUSH_DEFER_MAX_S
        if slack_s < FLUSH_SLACK_S and not overdue:
            return False  # the clock stays put, so no write ends the chunk either
        self._flush_clock = now
        if self.writer.maybe_flush():
            self._flushed_at = now
            return True
        return False

    def raw(self, t: float, name: str, direction: str, data: bytes) -> None:
        """Bytes read from (``rx``) or written to (``tx``) a vehicle's port."""
        topic = self.topics(name).serial_rx if direction == "rx" else self.topics(name).serial_tx
        self.writer.write(topic, log_time_ns(t), {"t": t, "n": len(data), "hex": data.hex()})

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
            log_time_ns(t),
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
