"""The records of an MCAP file in file order, parsed fast: the layer under `reader`.

`fast_records` parses records with `struct.unpack_from` over each decompressed chunk (no
per-field stream reads, no `Message` objects) and yields messages as `RawMessage` tuples;
`mcap_records` gives the same from the library's `StreamReader` (for cross-checks and
benchmarks). `top_level_records` reads only the records outside chunks that it is asked for and
seeks past the rest, chunks unopened (metadata costs a few reads even on a long log). None of
them opens a file or forgives a damaged one: a record cut short raises one of
`TRUNCATION_ERRORS`, which `reader` turns into the end of a truncated log.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Callable, Collection, Iterator
from io import BytesIO
from typing import IO, Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import (
    EndOfFile,
    InvalidMagic,
    McapError,
    RecordLengthLimitExceeded,
    UnsupportedCompressionError,
)
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    Metadata,
    Schema,
)
from mcap.stream_reader import StreamReader

try:  # zstandard raises its own error type on a truncated chunk
    from zstandard import ZstdError as _ZstdError
except ImportError:  # pragma: no cover
    _ZstdError = McapError  # type: ignore[assignment,misc]

TRUNCATION_ERRORS = (
    McapError, struct.error, _ZstdError, EOFError, ValueError, MemoryError, OverflowError
)  # fmt: skip

RECORD_SIZE_LIMIT = 1 << 30
MAGIC = b"\x89MCAP0\r\n"
_REC_HEAD = struct.Struct("<BQ")  # opcode, length
_MSG_HEAD = struct.Struct("<HIQQ")  # channel, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct("<QQQII")  # start, end, uncompressed size, crc, compression length
_U64 = struct.Struct("<Q")
_OP_MESSAGE = int(Opcode.MESSAGE)
_OP_CHUNK = int(Opcode.CHUNK)
_OP_SCHEMA = int(Opcode.SCHEMA)
_OP_CHANNEL = int(Opcode.CHANNEL)
_OP_FOOTER = int(Opcode.FOOTER)

# A message from the fast parser: (channel_id, sequence, log_time, publish_time, data).
RawMessage = tuple[int, int, int, int, bytes]

# The top-level records the readers here use; indexes, statistics and attachments are skipped
# unparsed (they repeat what the chunks hold), which saves ~40 % of a read.
_TOP_LEVEL: dict[int, Callable[[ReadDataStream], McapRecord]] = {
    int(Opcode.CHANNEL): Channel.read,
    int(Opcode.DATA_END): DataEnd.read,
    int(Opcode.FOOTER): Footer.read,
    int(Opcode.HEADER): Header.read,
    int(Opcode.METADATA): Metadata.read,
    int(Opcode.SCHEMA): Schema.read,
}


def _read_exact(f: IO[bytes], n: int) -> bytes:
    data = f.read(n)
    if len(data) != n:
        raise EndOfFile(f"record cut short: {len(data)} of {n} bytes")
    return data


def _read_magic(f: IO[bytes]) -> None:
    magic = _read_exact(f, len(MAGIC))
    if magic != MAGIC:
        raise InvalidMagic(tuple(magic))


def _read_head(f: IO[bytes]) -> tuple[int, int]:
    """The next record's (opcode, length), its body not read."""
    head = f.read(9)
    if len(head) != 9:
        raise EndOfFile(f"record header cut short: {len(head)} of 9 bytes")
    opcode, length = _REC_HEAD.unpack(head)
    if length > RECORD_SIZE_LIMIT:
        raise RecordLengthLimitExceeded(opcode, length, RECORD_SIZE_LIMIT)
    return opcode, length


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        try:
            import zstandard
        except ImportError as exc:  # pragma: no cover
            raise UnsupportedCompressionError("zstandard") from exc
        return bytes(zstandard.decompress(data, size))
    if compression == "lz4":
        try:
            import lz4.frame
        except ImportError as exc:  # pragma: no cover
            raise UnsupportedCompressionError("lz4") from exc
        return bytes(lz4.frame.decompress(data))
    return data  # "" (or an unknown name, read as uncompressed like the library does)


def _chunk_records(body: bytes) -> list[Any]:
    """The schemas, channels and messages of one chunk record's body, in order."""
    _start, _end, size, _crc, clen = _CHUNK_HEAD.unpack_from(body, 0)
    compression = body[32 : 32 + clen].decode()
    (dlen,) = _U64.unpack_from(body, 32 + clen)
    data = _decompress(compression, body[40 + clen : 40 + clen + dlen], size)
    out: list[Any] = []
    append = out.append
    rec_head = _REC_HEAD.unpack_from
    msg_head = _MSG_HEAD.unpack_from
    off, end = 0, len(data)
    while off < end:
        opcode, length = rec_head(data, off)
        off += 9
        if opcode == _OP_MESSAGE:
            cid, seq, log_time, pub_time = msg_head(data, off)
            append((cid, seq, log_time, pub_time, data[off + 22 : off + length]))
        elif opcode == _OP_CHANNEL:
            append(Channel.read(ReadDataStream(BytesIO(data[off : off + length]))))
        elif opcode == _OP_SCHEMA:
            append(Schema.read(ReadDataStream(BytesIO(data[off : off + length]))))
        off += length
    if off > end:
        raise EndOfFile("chunk record runs past the chunk's data")
    return out


def fast_records(f: IO[bytes]) -> Iterator[McapRecord | RawMessage]:
    """Records in file order, chunks opened; messages as `RawMessage` tuples."""
    _read_magic(f)
    while True:
        opcode, length = _read_head(f)
        body = _read_exact(f, length)
        if opcode == _OP_CHUNK:
            yield from _chunk_records(body)
        elif opcode == _OP_MESSAGE:
            cid, seq, log_time, pub_time = _MSG_HEAD.unpack_from(body, 0)
            yield (cid, seq, log_time, pub_time, body[22:])
        else:
            parse = _TOP_LEVEL.get(opcode)
            if parse is not None:
                yield parse(ReadDataStream(BytesIO(body)))
            if opcode == _OP_FOOTER:
                _read_magic(f)
                return


def mcap_records(f: IO[bytes]) -> Iterator[McapRecord | RawMessage]:
    """The library's streaming reader, messages turned into `RawMessage` tuples."""
    for record in StreamReader(f, record_size_limit=RECORD_SIZE_LIMIT).records:
        if isinstance(record, Message):
            yield (
                record.channel_id,
                record.sequence,
                record.log_time,
                record.publish_time,
                record.data,
            )
        else:
            yield record


def top_level_records(f: IO[bytes], opcodes: Collection[int]) -> Iterator[McapRecord]:
    """The records outside chunks whose opcode is in `opcodes` (header, schema, channel,
    metadata, data end or footer), parsed, in file order; every other record (chunks, indexes,
    statistics) is sought past unread. Ends at the footer."""
    wanted = {int(op) for op in opcodes} & set(_TOP_LEVEL)
    _read_magic(f)
    while True:
        opcode, length = _read_head(f)
        if opcode in wanted:
            yield _TOP_LEVEL[opcode](ReadDataStream(BytesIO(_read_exact(f, length))))
        elif opcode == _OP_FOOTER:
            return
        else:  # a seek past the end is found by the next header's read
            f.seek(length, os.SEEK_CUR)


def record_parser(backend: str) -> Callable[[IO[bytes]], Iterator[McapRecord | RawMessage]]:
    """The record parser of a `backend` name ("fast" or "mcap")."""
    if backend == "fast":
        return fast_records
    if backend == "mcap":
        return mcap_records
    raise ValueError(f"unknown backend {backend!r} (fast or mcap)")
