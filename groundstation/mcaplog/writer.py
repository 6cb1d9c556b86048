"""MCAP log writer (zstd chunks, JSON messages with JSON Schemas, as Foxglove opens them).

Speed: payloads are encoded by `fastjson` (orjson; the stdlib json decides whatever orjson
refuses) and records written by `McapRecordWriter`, which writes the same bytes as
`mcap.writer.Writer` but does the per-message work in ~1 us instead of ~4-5 us; encoding went
from ~7-11 us to <1 us a message. `LogWriter(backend="mcap")` keeps the previous path (stdlib
json and the library's writer) for benchmarks and cross-checks; both give the same records
and values (tests/test_mcaplog_speed.py). The options weighed (benchmarks/log_io.py): lz4 is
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
import struct
import sys
import time
import zlib
from array import array
from collections.abc import Callable, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, Any, Literal

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC, CompressionType, Writer

from groundstation.mcaplog import fastjson
from groundstation.mcaplog.payloads import log_message
from groundstation.mcaplog.schemas import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    SCHEMAS,
    LogLevel,
    schema_bytes,
    validation_errors,
)
from groundstation.mcaplog.topics import EVENTS_TOPIC, McapLogError, schema_for_topic

DEFAULT_CHUNK_SIZE = 256 * 1024  # bytes of uncompressed records before a chunk is closed
DEFAULT_FLUSH_INTERVAL_S = 1.0  # wall-clock seconds between forced chunk ends


def encode_json(payload: Mapping[str, Any]) -> bytes:
    """Compact JSON; numpy values converted; NaN/inf become null (JSON cannot carry them)."""
    return fastjson.dumps(payload)


_MSG_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_MSG_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, records length
_CHUNK_HEAD = struct.Struct("<BQQQQI")  # opcode, length, start, end, uncompressed size, crc
_OP_MESSAGE = int(Opcode.MESSAGE)
_OP_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
_OP_CHUNK = int(Opcode.CHUNK)
_BIG_ENDIAN = sys.byteorder == "big"
_NO_TIME = 1 << 64  # above every uint64 log time


def _record(rec: McapRecord) -> bytes:
    b = RecordBuilder()
    rec.write(b)
    return bytes(b.end())


class McapRecordWriter:
    """The subset of `mcap.writer.Writer` that LogWriter uses, with a fast message path.

    It writes the same bytes as `mcap.writer.Writer(stream, chunk_size, compression)` with the
    library's defaults (all indexes, repeated schemas and channels, statistics, summary
    offsets, chunk and summary CRCs, no data-section CRC) for the same calls: the rare records
    (header, schemas, channels, metadata, summary) go through the library's own record classes,
    and only the per-message work is done here: one `struct.pack` of the message header into
    the chunk's `bytearray`, the message index kept as an `array('Q')` per channel and packed
    once per chunk, the file statistics folded in per chunk. (mcap 1.6's writer builds a
    `Message` dataclass and makes ~15 Python calls per message: ~4-5 us; this ~0.6-1 us.)
    tests/test_mcaplog_speed.py checks the byte identity against the library.
    """

    def __init__(
        self,
        stream: IO[bytes],
        chunk_size: int = 1024 * 1024,
        compression: CompressionType = CompressionType.ZSTD,
    ) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        if compression == CompressionType.ZSTD:
            import zstandard

            self._compression = "zstd"
            self._compress: Callable[[bytes], bytes] = zstandard.ZstdCompressor().compress
        elif compression == CompressionType.LZ4:
            import lz4.frame

            self._compression = "lz4"
            self._compress = lz4.frame.compress
        else:
            self._compression = ""
            self._compress = bytes
        self._pos = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        # the chunk in progress
        self._chunk = bytearray()
        self._chunk_start = _NO_TIME  # lowest log time in the chunk (_NO_TIME while empty)
        self._chunk_end = 0
        self._index: dict[int, array[int]] = {}  # channel -> log_time, offset, log_time, ...
        # statistics
        self._message_count = 0
        self._start_time = 0
        self._end_time = 0
        self._channel_counts: dict[int, int] = {}
        self._chunk_count = 0
        self._metadata_count = 0

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._pos += len(data)

    def start(self, profile: str = "", library: str = "") -> None:
        self._pos = self._stream.tell()
        self._write(MCAP0_MAGIC)
        self._write(_record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._chunk += _record(schema)
        self._maybe_finalize_chunk()
        return schema.id

    def register_channel(
        self,
        topic: str,
        message_encoding: str,
        schema_id: int,
        metadata: dict[str, str] | None = None,
    ) -> int:
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=message_encoding,
            schema_id=schema_id,
            metadata=dict(metadata or {}),
        )
        self._channels.append(channel)
        self._chunk += _record(channel)
        self._maybe_finalize_chunk()
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._metadata_count += 1
        rec = _record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=self._pos, length=len(rec), name=name))
        self._write(rec)

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        # the hot path: the file-wide statistics are folded in per chunk (_finalize_chunk)
        chunk = self._chunk
        offset = len(chunk)
        chunk += _MSG_HEAD.pack(_OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time,
                                publish_time)  # fmt: skip
        chunk += data
        idx = self._index.get(channel_id)
        if idx is None:
            idx = self._index[channel_id] = array("Q")
        idx.append(log_time)
        idx.append(offset)
        if log_time < self._chunk_start:
            self._chunk_start = log_time
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        if len(chunk) > self._chunk_size:
            self._finalize_chunk()

    def _maybe_finalize_chunk(self) -> None:
        if len(self._chunk) > self._chunk_size:
            self._finalize_chunk()

    def _finalize_chunk(self) -> None:
        if not self._index:  # no message in the chunk (maybe schemas or channels: they wait)
            return
        self._chunk_count += 1
        # the file-wide statistics, as mcap's writer keeps them per message
        if self._message_count == 0 or self._chunk_start < self._start_time:
            self._start_time = self._chunk_start
        if self._chunk_end > self._end_time:
            self._end_time = self._chunk_end
        counts = self._channel_counts
        for cid, idx in self._index.items():  # channels in order of first message, as mcap
            n = len(idx) // 2
            counts[cid] = counts.get(cid, 0) + n
            self._message_count += n
        data = bytes(self._chunk)
        compressed = self._compress(data)
        name = self._compression.encode()
        body_len = 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(compressed)
        head = (
            _CHUNK_HEAD.pack(_OP_CHUNK, body_len, self._chunk_start, self._chunk_end, len(data),
                             zlib.crc32(data))
            + struct.pack("<I", len(name)) + name + struct.pack("<Q", len(compressed))
        )  # fmt: skip
        chunk_start = self._pos
        self._write(head)
        self._write(compressed)
        index_start = self._pos
        offsets: dict[int, int] = {}
        parts: list[bytes] = []
        n = 0
        for cid, idx in self._index.items():
            if _BIG_ENDIAN:  # pragma: no cover
                idx.byteswap()
            entries = idx.tobytes()
            offsets[cid] = index_start + n
            rec = _MSG_INDEX_HEAD.pack(_OP_MESSAGE_INDEX, 6 + len(entries), cid, len(entries))
            parts.append(rec)
            parts.append(entries)
            n += len(rec) + len(entries)
        self._write(b"".join(parts))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=self._chunk_start,
                message_end_time=self._chunk_end,
                chunk_start_offset=chunk_start,
                chunk_length=len(head) + len(compressed),
                message_index_offsets=offsets,
                message_index_length=n,
                compression=self._compression,
                compressed_size=len(compressed),
                uncompressed_size=len(data),
            )
        )
        self._chunk = bytearray()
        self._chunk_start = _NO_TIME
        self._chunk_end = 0
        self._index = {}

    def flush(self) -> None:
        """End the chunk in progress (if it has messages) and flush the stream."""
        self._finalize_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """The last chunk, data end, summary and footer, as `mcap.writer.Writer.finish`."""
        self._finalize_chunk()
        self._write(_record(DataEnd(data_section_crc=0)))
        summary_start = self._pos
        b = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list[Any]) -> None:
            start = b.count
            for r in records:
                r.write(b)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + start,
                    group_length=b.count - start,
                )
            )

        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        stats = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=self._channel_counts,
            chunk_count=self._chunk_count,
            message_count=self._message_count,
            metadata_count=self._metadata_count,
            message_start_time=self._start_time,
            message_end_time=self._end_time,
            schema_count=len(self._schemas),
        )
        group(Opcode.STATISTICS, [stats])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        summary = bytes(b.end())
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
            crc,
        )
        self._write(summary)
        self._write(
            _record(
                Footer(
                    summary_start=summary_start,
                    summary_offset_start=summary_offset_start,
                    summary_crc=crc,
                )
            )
        )
        self._write(MCAP0_MAGIC)


class LogWriter:
    """Writes quadlink topics to one MCAP file. Use as a context manager.

    Schemas and channels are registered lazily on first use of a topic. `clock` (seconds,
    monotonic) and `flush_interval_s` are injectable so tests can force a flush.

    `backend`: "fast" (default) encodes with `fastjson` (orjson) and writes records with
    `McapRecordWriter`; "mcap" is the previous path (stdlib `json` and `mcap.writer.Writer`),
    kept for benchmarks and cross-checks. Both write the same records and the same values.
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
    ) -> None:
        if backend not in ("fast", "mcap"):
            raise ValueError(f"unknown backend {backend!r} (fast or mcap)")
        self.path = Path(path)
        self._clock = clock
        self._flush_interval_s = flush_interval_s
        self._fsync = fsync
        self._validate = validate
        # `opener`: how to open the output (default: a plain file); a real-time shell passes one
        # that hands the writes to a background thread (groundstation.bgfile).
        self._file: IO[bytes] = (
            open(self.path, "wb")  # noqa: SIM115 (closed in close())
            if opener is None
            else opener(self.path)
        )
        self._writer: McapRecordWriter | Writer
        if backend == "fast":
            self._writer = McapRecordWriter(self._file, chunk_size, CompressionType.ZSTD)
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

    def write(
        self,
        topic: str,
        log_time_ns: int,
        payload: Mapping[str, Any],
        publish_time_ns: int | None = None,
    ) -> None:
        """Append one message. `log_time_ns` is the (simulation or wall) time in integer ns."""
        if self._closed:
            raise McapLogError(f"write to {topic!r} after the log {self.path} was closed")
        if type(log_time_ns) is int:  # the common case, checked cheaply
            t = log_time_ns
        elif isinstance(log_time_ns, int | np.integer):
            t = int(log_time_ns)
        else:
            t = -1
        if t < 0:
            raise McapLogError(f"log_time_ns must be a non-negative int, got {log_time_ns!r}")
        cid = self._channel_ids.get(topic)
        if cid is None:
            cid = self._channel(topic)
        data = self._encode(payload)
        if self._validate:
            schema_name = schema_for_topic(topic)
            errors = validation_errors(fastjson.loads(data), SCHEMAS[schema_name])
            if errors:
                raise McapLogError(f"payload on {topic} violates {schema_name}: {errors}")
        seq = self._sequence[cid] = self._sequence[cid] + 1
        # positional: (channel_id, log_time, data, publish_time, sequence) in both backends
        self._add_message(cid, t, data, t if publish_time_ns is None else int(publish_time_ns), seq)
        if self._clock() - self._last_flush >= self._flush_interval_s:  # = maybe_flush()
            self.flush()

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
        try:
            self._writer.finish()
        finally:
            self._file.close()

    @property
    def closed(self) -> bool:
        return self._closed
