"""MCAP log writer (zstd chunks, JSON messages with JSON Schemas, as Foxglove opens them).

Speed: payloads are encoded by `fastjson` (orjson; the stdlib json decides whatever orjson
refuses) and records written by `McapRecordWriter` (records.py), which writes the same bytes as
`mcap.writer.Writer` but does the per-message work in ~1 us instead of ~4-5 us; encoding went
from ~7-11 us to <1 us a message. `LogWriter(backend="mcap")` keeps the previous path (stdlib
json and the library's writer) for benchmarks and cross-checks; both give the same records
and values (tests/groundstation/mcaplog/test_mcaplog_speed.py). The options weighed
(benchmarks/log_io.py): lz4 is
~10 % faster to write than zstd but makes ~30 % bigger files, no compression ~7x bigger ones;
chunk CRCs cost ~0.3 us a message and are kept (skipping them would change the file).

Crash safety: the writer buffers messages in an in-memory chunk and only writes a chunk
when it exceeds `chunk_size` or on `finish()`, so a crash could lose the whole chunk. This
writer ends the current chunk about once per `flush_interval_s` of wall clock: on every
`write` (and on `maybe_flush()`, for shells that may go quiet) it reads the injected clock and,
when the interval has elapsed, calls the record writer's `flush()` (as `mcap.writer.Writer.flush`
of mcap >= 1.6: "finishes the chunk in progress, writes everything buffered so far to the
output stream and flushes the stream"; for older mcap the private `_Writer__finalize_chunk` is
used instead) and optionally `os.fsync`. The file then ends on a record boundary and
everything before it is readable with a streaming reader even though the summary and footer
are missing (reader.py tolerates that). Cost: one chunk per second (plus its message index)
instead of one per `chunk_size` bytes, which slightly lowers the compression ratio.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Literal

import numpy as np
from mcap.writer import CompressionType, Writer

from groundstation.mcaplog import fastjson
from groundstation.mcaplog.clock import CLOCK_METADATA, ClockOrigin
from groundstation.mcaplog.errors import McapLogError
from groundstation.mcaplog.payloads import log_message
from groundstation.mcaplog.records import McapRecordWriter
from groundstation.mcaplog.schemas.registry import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    SCHEMAS,
    LogLevel,
    schema_bytes,
    validation_errors,
)
from groundstation.mcaplog.topics import EVENTS_TOPIC, schema_for_topic

DEFAULT_CHUNK_SIZE = 256 * 1024  # bytes of uncompressed records before a chunk is closed
DEFAULT_FLUSH_INTERVAL_S = 1.0  # wall-clock seconds between forced chunk ends
# the real-time shells' (the runtime's, `firmware-emu serve`'s): they end a chunk only after a
# tick, so a SIGKILL costs at most this plus one tick (and serve's deferral) of their log,
# ≤ 0.25 s (issue 15; tests/system/test_sigkill_logs.py); the cost: benchmarks/log_flush.py
REALTIME_FLUSH_INTERVAL_S = 0.15


def encode_json(payload: Mapping[str, Any]) -> bytes:
    """Compact JSON; numpy values converted; NaN/inf become null (JSON cannot carry them)."""
    return fastjson.dumps(payload)


class LogWriter:
    """Writes quadlink topics to one MCAP file. Use as a context manager.

    Schemas and channels are registered lazily on first use of a topic. `clock` (seconds,
    monotonic) and `flush_interval_s` are injectable so tests can force a flush.

    `backend`: "fast" (default) encodes with `fastjson` (orjson) and writes records with
    `McapRecordWriter`; "mcap" is the previous path (stdlib `json` and `mcap.writer.Writer`),
    kept for benchmarks and cross-checks. Both write the same records and the same values.
    ``background`` (fast backend): chunks are compressed and written on a worker thread
    (`McapRecordWriter`); the same bytes, and `flush`/`close` still return once they are out.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        profile: str = "quadlink",
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        *,
        flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
        fsync: bool = False,
        validate: bool = False,
        metadata: Mapping[str, str] | None = None,
        opener: Callable[[Path], IO[bytes]] | None = None,
        backend: Literal["fast", "mcap"] = "fast",
        background: bool = False,
    ) -> None:
        if backend not in ("fast", "mcap"):
            raise ValueError(f"unknown backend {backend!r} (fast or mcap)")
        self.path = Path(path)
        self._clock = clock
        self._flush_interval_s = flush_interval_s
        self._fsync = fsync
        self._validate = validate
        # `opener`: how to open the output (default: a plain file); a real-time shell passes one
        # that hands the writes to a background thread (groundstation.mcaplog.bgfile).
        self._file: IO[bytes] = (
            open(self.path, "wb")  # noqa: SIM115 (closed in close())
            if opener is None
            else opener(self.path)
        )
        self._writer: McapRecordWriter | Writer
        if backend == "fast":
            self._writer = McapRecordWriter(
                self._file, chunk_size, CompressionType.ZSTD, background=background
            )
            self._encode: Callable[[Any], bytes] = fastjson.dumps
        else:
            self._writer = Writer(
                self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD
            )
            self._encode = fastjson.dumps_stdlib
        self._add_message = self._writer.add_message
        self._writer.start(profile=profile, library="quadlink-mcaplog")
        if metadata:
            self._writer.add_metadata("quadlink", dict(metadata))
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._last_flush = clock()
        self._closed = False
        self.flush_count = 0  # chunks ended by the flush timer (for tests and diagnostics)

    # -- context manager ----------------------------------------------------------------------
    def __enter__(self) -> LogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- writing ------------------------------------------------------------------------------
    def _channel(self, topic: str) -> int:
        cid = self._channel_ids.get(topic)
        if cid is not None:
            return cid
        schema_name = schema_for_topic(topic)  # raises UnknownTopicError
        sid = self._schema_ids.get(schema_name)
        if sid is None:
            sid = self._writer.register_schema(
                name=schema_name, encoding=SCHEMA_ENCODING, data=schema_bytes(schema_name)
            )
            self._schema_ids[schema_name] = sid
        cid = self._writer.register_channel(
            topic=topic, message_encoding=MESSAGE_ENCODING, schema_id=sid
        )
        self._channel_ids[topic] = cid
        self._sequence[cid] = 0
        return cid

    def _checked(self, topic: str, log_time_ns: Any) -> tuple[int, int]:
        """(channel, log time) of a write, or the error it deserves: the log is closed, the
        time is not a non-negative int, the topic is unknown (`UnknownTopicError`)."""
        if self._closed:
            raise McapLogError(f"write to {topic!r} after the log {self.path} was closed")
        t = int(log_time_ns) if isinstance(log_time_ns, int | np.integer) else -1
        if t < 0:
            raise McapLogError(f"log_time_ns must be a non-negative int, got {log_time_ns!r}")
        cid = self._channel_ids.get(topic)
        return (self._channel(topic) if cid is None else cid), t

    def write(
        self,
        topic: str,
        log_time_ns: int,
        payload: Mapping[str, Any],
        publish_time_ns: int | None = None,
    ) -> None:
        """Append one message. `log_time_ns` is the (simulation or wall) time in integer ns."""
        cid = self._channel_ids.get(topic)  # emptied by close(): a closed log takes the check
        if cid is None or type(log_time_ns) is not int or log_time_ns < 0:
            cid, log_time_ns = self._checked(topic, log_time_ns)
        data = self._encode(payload)
        if self._validate:
            self._check_payload(topic, data)
        seq = self._sequence[cid] = self._sequence[cid] + 1
        publish = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        # positional: (channel_id, log_time, data, publish_time, sequence) in both backends
        self._add_message(cid, log_time_ns, data, publish, seq)
        if self._clock() - self._last_flush >= self._flush_interval_s:  # = maybe_flush()
            self.flush()

    def _check_payload(self, topic: str, data: bytes) -> None:
        schema_name = schema_for_topic(topic)
        errors = validation_errors(fastjson.loads(data), SCHEMAS[schema_name])
        if errors:
            raise McapLogError(f"payload on {topic} violates {schema_name}: {errors}")

    def clock_origin(self, monotonic_s: float) -> ClockOrigin:
        """Record that this log's t = 0 is ``time.monotonic()`` = ``monotonic_s`` (see
        `mcaplog.clock`: how logs of different processes are merged)."""
        origin = ClockOrigin.now_for(monotonic_s)
        self._writer.add_metadata(CLOCK_METADATA, origin.metadata())
        return origin

    def event(
        self,
        log_time_ns: int,
        message: str,
        level: LogLevel | int = LogLevel.INFO,
        name: str = "quadlink",
        file: str = "",
        line: int = 0,
    ) -> None:
        """A foxglove.Log record on `/events`."""
        self.write(EVENTS_TOPIC, log_time_ns, log_message(log_time_ns, message, level, name,
                                                          file, line))  # fmt: skip

    # -- flushing -----------------------------------------------------------------------------
    def maybe_flush(self) -> bool:
        """End the current chunk if `flush_interval_s` has passed since the last flush."""
        if self._clock() - self._last_flush >= self._flush_interval_s:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """End the current chunk now and push it to the OS (and the disk if `fsync`)."""
        if self._closed:
            return
        w: Any = self._writer
        if hasattr(w, "flush"):
            w.flush()
        else:  # mcap < 1.6: no public flush; end the chunk with the internal finaliser
            w._Writer__finalize_chunk()
            self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._last_flush = self._clock()
        self.flush_count += 1

    def close(self) -> None:
        """Write the last chunk, the summary (schemas, channels, statistics, indexes) and the
        footer, then close the file. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._channel_ids = {}  # later writes take `_checked`, which refuses them
        try:
            self._writer.finish()
        finally:
            self._file.close()

    @property
    def closed(self) -> bool:
        return self._closed
