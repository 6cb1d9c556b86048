"""`McapRecordWriter`: MCAP records written as `mcap.writer.Writer` writes them, faster.

The same calls give the same bytes as the library's writer
(tests/groundstation/mcaplog/test_mcaplog_speed.py,
across compressions, chunk sizes and flushes), but the per-message work is ~1 µs instead of
~4–5 µs: a message is packed with one precomputed `struct`, appended to the chunk buffer, and
its index entry kept in an `array`. Chunks, message indexes, the summary and the footer use
the library's record classes. `LogWriter` (writer.py) is its only user in the package.
"""

from __future__ import annotations

import struct
import sys
import zlib
from array import array
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import IO, Any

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
from mcap.writer import MCAP0_MAGIC, CompressionType

_MSG_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_PACK_MSG_HEAD = _MSG_HEAD.pack
_MSG_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, records length
_CHUNK_HEAD = struct.Struct("<BQQQQI")  # opcode, length, start, end, uncompressed size, crc
_OP_MESSAGE = int(Opcode.MESSAGE)
_OP_MESSAGE_INDEX = int(Opcode.MESSAGE_INDEX)
_OP_CHUNK = int(Opcode.CHUNK)
_BIG_ENDIAN = sys.byteorder == "big"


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
    tests/groundstation/mcaplog/test_mcaplog_speed.py checks the byte identity against the library.
    """

    def __init__(
        self,
        stream: IO[bytes],
        chunk_size: int = 1024 * 1024,
        compression: CompressionType = CompressionType.ZSTD,
        *,
        background: bool = False,
    ) -> None:
        """``background``: compress and write the chunks (and metadata) on one worker thread,
        in order, while the caller goes on (zstd and the file write release the GIL);
        `flush` and `finish` wait for it, so the bytes and when they are out are as without."""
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
        # the summary's chunk indexes, encoded as they are made: ~330 bytes a chunk where the
        # record objects took ~2.3 kB (a real-time shell ends a chunk every 0.15 s: 56 MB/h)
        self._chunk_indexes = bytearray()
        self._metadata_indexes: list[MetadataIndex] = []
        # the chunk in progress
        self._chunk = bytearray()
        self._index: dict[int, array[int]] = {}  # channel -> log_time, offset, log_time, ...
        # statistics
        self._message_count = 0
        self._start_time = 0
        self._end_time = 0
        self._channel_counts: dict[int, int] = {}
        self._chunk_count = 0
        self._metadata_count = 0
        # the worker (background): chunks and metadata records still being written, in order
        self._pool = (
            ThreadPoolExecutor(max_workers=1, thread_name_prefix="mcap-chunks")
            if background and self._compression
            else None
        )
        self._jobs: deque[Future[None]] = deque()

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
        self._run(self._emit_metadata, name, _record(Metadata(name=name, metadata=data)))

    def _emit_metadata(self, name: str, rec: bytes) -> None:
        self._metadata_indexes.append(MetadataIndex(offset=self._pos, length=len(rec), name=name))
        self._write(rec)

    def _run(self, job: Callable[..., None], *args: Any) -> None:
        """``job(*args)`` now, or queued on the worker after the jobs before it."""
        if self._pool is None:
            job(*args)
            return
        jobs = self._jobs
        while jobs and jobs[0].done():
            jobs.popleft().result()  # a failed write raises here, at the next record
        jobs.append(self._pool.submit(job, *args))

    def _wait(self) -> None:
        """Every queued job done (its error raised)."""
        jobs = self._jobs
        while jobs:
            jobs.popleft().result()

    def add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0
    ) -> None:
        # the hot path: the chunk's time range and the file-wide statistics are folded in per
        # chunk (_finalize_chunk), from the message index
        chunk = self._chunk
        idx = self._index.get(channel_id)
        if idx is None:
            idx = self._index[channel_id] = array("Q")
        idx.append(log_time)
        idx.append(len(chunk))
        chunk += _PACK_MSG_HEAD(_OP_MESSAGE, 22 + len(data), channel_id, sequence, log_time,
                                publish_time)  # fmt: skip
        chunk += data
        if len(chunk) > self._chunk_size:
            self._finalize_chunk()

    def _maybe_finalize_chunk(self) -> None:
        if len(self._chunk) > self._chunk_size:
            self._finalize_chunk()

    def _finalize_chunk(self) -> None:
        index = self._index
        if not index:  # no message in the chunk (maybe schemas or channels: they wait)
            return
        self._chunk_count += 1
        # the chunk's time range: the lowest and highest log time in its message index
        start = min(min(idx[::2]) for idx in index.values())
        end = max(max(idx[::2]) for idx in index.values())
        # the file-wide statistics, as mcap's writer keeps them per message
        if self._message_count == 0 or start < self._start_time:
            self._start_time = start
        if end > self._end_time:
            self._end_time = end
        counts = self._channel_counts
        for cid, idx in index.items():  # channels in order of first message, as mcap
            n = len(idx) // 2
            counts[cid] = counts.get(cid, 0) + n
            self._message_count += n
        data = bytes(self._chunk)
        self._chunk = bytearray()
        self._index = {}
        self._run(self._emit_chunk, data, index, start, end)

    def _emit_chunk(self, data: bytes, index: dict[int, array[int]], start: int, end: int) -> None:
        """Compress and write one chunk and its message indexes; note its chunk index."""
        compressed = self._compress(data)
        name = self._compression.encode()
        body_len = 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(compressed)
        head = (
            _CHUNK_HEAD.pack(_OP_CHUNK, body_len, start, end, len(data), zlib.crc32(data))
            + struct.pack("<I", len(name)) + name + struct.pack("<Q", len(compressed))
        )  # fmt: skip
        chunk_start = self._pos
        self._write(head)
        self._write(compressed)
        index_start = self._pos
        offsets: dict[int, int] = {}
        parts: list[bytes] = []
        n = 0
        for cid, idx in index.items():
            if _BIG_ENDIAN:  # pragma: no cover
                idx.byteswap()
            entries = idx.tobytes()
            offsets[cid] = index_start + n
            rec = _MSG_INDEX_HEAD.pack(_OP_MESSAGE_INDEX, 6 + len(entries), cid, len(entries))
            parts.append(rec)
            parts.append(entries)
            n += len(rec) + len(entries)
        self._write(b"".join(parts))
        self._chunk_indexes += _record(
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=chunk_start,
                chunk_length=len(head) + len(compressed),
                message_index_offsets=offsets,
                message_index_length=n,
                compression=self._compression,
                compressed_size=len(compressed),
                uncompressed_size=len(data),
            )
        )

    def flush(self) -> None:
        """End the chunk in progress (if it has messages) and flush the stream."""
        self._finalize_chunk()
        self._wait()
        self._stream.flush()

    def finish(self) -> None:
        """The last chunk, data end, summary and footer, as `mcap.writer.Writer.finish`."""
        self._finalize_chunk()
        if self._pool is not None:
            try:
                self._wait()
            finally:
                self._pool.shutdown()
                self._pool = None
        self._write(_record(DataEnd(data_section_crc=0)))
        summary_start = self._pos
        b = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list[Any] | bytes | bytearray) -> None:
            start = b.count
            if isinstance(records, bytes | bytearray):  # already encoded
                b.write(records)
            else:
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
