"""Read quadlink MCAP logs back: decoded messages and a per-channel summary.

Reading is sequential (`mcap.stream_reader.StreamReader`), in file order, so it works the
same on a finished file and on one whose writer crashed or is still open (no summary, no
footer, maybe a half-written record at the end): with `allow_truncated=True` (the default) the
messages up to the last complete chunk are returned and the damaged tail is ignored.
Messages come in file order, which is write order; sort by `log_time_ns` if you need to.

Speed: the default `backend="fast"` parses records with `struct.unpack_from` over each
decompressed chunk (no per-field stream reads, no `Message` objects) and decodes JSON with
`fastjson` (orjson); it yields the same messages as the library's `StreamReader`, which
`backend="mcap"` still uses (with stdlib json) for cross-checks and benchmarks. A chunk's
messages come only once the whole chunk has been read and decompressed, as with the library.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from io import BytesIO
from typing import IO, Any, Literal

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

from groundstation.mcaplog import fastjson
from groundstation.mcaplog.errors import McapLogError

try:  # zstandard raises its own error type on a truncated chunk
    from zstandard import ZstdError as _ZstdError
except ImportError:  # pragma: no cover
    _ZstdError = McapError  # type: ignore[assignment,misc]

_TRUNCATION_ERRORS = (
    McapError, struct.error, _ZstdError, EOFError, ValueError, MemoryError, OverflowError
)  # fmt: skip


@dataclass(frozen=True)
class LoggedMessage:
    topic: str
    log_time_ns: int
    data: dict[str, Any]
    schema_name: str
    publish_time_ns: int = 0
    sequence: int = 0


_new_object = object.__new__


def _logged_message(
    topic: str, log_time_ns: int, data: Any, schema_name: str, publish_time_ns: int, sequence: int
) -> LoggedMessage:
    """`LoggedMessage(...)` in a third of the time: a frozen dataclass's generated `__init__`
    sets each field through `object.__setattr__` (~2 us for six); this fills the instance's
    `__dict__` at once, giving an equal object (it has no `__post_init__` and no slots:
    tests/groundstation/mcaplog/test_mcaplog_speed.py checks)."""
    m = _new_object(LoggedMessage)
    m.__dict__.update(
        topic=topic,
        log_time_ns=log_time_ns,
        data=data,
        schema_name=schema_name,
        publish_time_ns=publish_time_ns,
        sequence=sequence,
    )
    return m


@dataclass
class ChannelSummary:
    topic: str
    schema_name: str
    message_encoding: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None


@dataclass
class LogSummary:
    profile: str
    channels: dict[str, ChannelSummary] = field(default_factory=dict)
    message_count: int = 0
    complete: bool = False  # footer seen: the writer closed the file
    tail_error: str = ""  # why reading stopped early when not complete (writer open/crashed)

    @property
    def counts(self) -> dict[str, int]:
        return {t: c.count for t, c in self.channels.items()}


Backend = Literal["fast", "mcap"]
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
_RawMessage = tuple[int, int, int, int, bytes]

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


def _fast_records(f: IO[bytes]) -> Iterator[McapRecord | _RawMessage]:
    """Records in file order, chunks opened; messages as `_RawMessage` tuples."""
    _read_magic(f)
    read = f.read
    while True:
        head = read(9)
        if len(head) != 9:
            raise EndOfFile(f"record header cut short: {len(head)} of 9 bytes")
        opcode, length = _REC_HEAD.unpack(head)
        if length > RECORD_SIZE_LIMIT:
            raise RecordLengthLimitExceeded(opcode, length, RECORD_SIZE_LIMIT)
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


def _mcap_records(f: IO[bytes]) -> Iterator[McapRecord | _RawMessage]:
    """The library's streaming reader, messages turned into `_RawMessage` tuples."""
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


def _records(
    path: str | os.PathLike[str],
    allow_truncated: bool,
    state: dict[str, Any],
    backend: Backend = "fast",
) -> Iterator[McapRecord | _RawMessage]:
    if backend not in ("fast", "mcap"):
        raise ValueError(f"unknown backend {backend!r} (fast or mcap)")
    with open(path, "rb") as f:
        try:  # the consumer's own exceptions never come in here, only the reader's
            yield from _fast_records(f) if backend == "fast" else _mcap_records(f)
        except _TRUNCATION_ERRORS as exc:
            if not allow_truncated:
                raise McapLogError(f"{path}: unreadable or truncated MCAP ({exc})") from exc
            state["tail_error"] = repr(exc)


def _iter(
    path: str | os.PathLike[str],
    topics: Iterable[str] | None,
    allow_truncated: bool,
    state: dict[str, Any],
    backend: Backend = "fast",
) -> Iterator[tuple[Channel, str, _RawMessage]]:
    """(channel, schema name, message) of the wanted topics; the header's profile, channels
    and whether the footer was seen go into `state`."""
    wanted = None if topics is None else set(topics)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    # channel id -> (channel, schema name), or None for an unwanted topic; rebuilt whenever a
    # schema or channel record comes (a later schema record can name an earlier channel's)
    resolved: dict[int, tuple[Channel, str] | None] = {}
    for record in _records(path, allow_truncated, state, backend):
        if type(record) is tuple:
            cid = record[0]
            try:
                target = resolved[cid]
            except KeyError:
                ch = channels.get(cid)
                if ch is None:
                    raise McapLogError(f"{path}: message on unknown channel {cid}") from None
                if wanted is not None and ch.topic not in wanted:
                    target = None
                else:
                    schema = schemas.get(ch.schema_id)
                    target = (ch, schema.name if schema else "")
                resolved[cid] = target
            if target is not None:
                yield target[0], target[1], record
        elif isinstance(record, Header):
            state["profile"] = record.profile
        elif isinstance(record, Schema):
            schemas[record.id] = record
            resolved.clear()
        elif isinstance(record, Channel):
            channels[record.id] = record
            resolved.clear()
            schema = schemas.get(record.schema_id)
            state.setdefault("channels", {})[record.topic] = (
                schema.name if schema else "",
                record.message_encoding,
            )
        elif isinstance(record, Footer):
            state["complete"] = True


def read_messages(
    path: str | os.PathLike[str],
    topics: Iterable[str] | None = None,
    *,
    allow_truncated: bool = True,
    backend: Backend = "fast",
) -> Iterator[LoggedMessage]:
    """Decoded messages of `topics` (all if None), in file order. A message whose payload is
    not a JSON object (corrupted inside an intact record) raises `McapLogError`, which names it
    and the fix (`groundstation log recover` drops such messages)."""
    state: dict[str, Any] = {}
    loads = fastjson.loads if backend == "fast" else json.loads
    for ch, schema_name, (_cid, seq, log_time, pub_time, data) in _iter(
        path, topics, allow_truncated, state, backend
    ):
        if ch.message_encoding != "json":
            raise McapLogError(f"{ch.topic}: cannot decode message encoding {ch.message_encoding}")
        try:
            payload = loads(data)
        except ValueError as e:  # JSONDecodeError, UnicodeDecodeError
            raise _corrupt(path, ch.topic, log_time, e) from None
        if type(payload) is not dict:
            raise _corrupt(path, ch.topic, log_time, f"a JSON {type(payload).__name__}")
        if backend == "fast":
            yield _logged_message(ch.topic, log_time, payload, schema_name, pub_time, seq)
        else:
            yield LoggedMessage(
                topic=ch.topic,
                log_time_ns=log_time,
                data=payload,
                schema_name=schema_name,
                publish_time_ns=pub_time,
                sequence=seq,
            )


def _corrupt(path: str | os.PathLike[str], topic: str, log_time: int, why: object) -> McapLogError:
    return McapLogError(
        f"{path}: corrupt message on {topic} at log time {log_time / 1e9:.3f} s (its payload is "
        f"not a JSON object: {why}); `groundstation log recover {path}` writes a copy without "
        "the corrupt messages"
    )


def summary(
    path: str | os.PathLike[str], *, allow_truncated: bool = True, backend: Backend = "fast"
) -> LogSummary:
    """Channels (topic, schema name, encoding, message count, time span) of a log."""
    state: dict[str, Any] = {}
    counts: dict[str, ChannelSummary] = {}
    total = 0
    for ch, schema_name, msg in _iter(path, None, allow_truncated, state, backend):
        t = msg[2]
        cs = counts.get(ch.topic)
        if cs is None:
            cs = counts[ch.topic] = ChannelSummary(ch.topic, schema_name, ch.message_encoding)
        cs.count += 1
        cs.first_ns = t if cs.first_ns is None else min(cs.first_ns, t)
        cs.last_ns = t if cs.last_ns is None else max(cs.last_ns, t)
        total += 1
    # channels registered but never written to (or only in a lost chunk) count 0
    for topic, (schema_name, enc) in state.get("channels", {}).items():
        counts.setdefault(topic, ChannelSummary(topic, schema_name, enc))
    return LogSummary(
        profile=state.get("profile", ""),
        channels=counts,
        message_count=total,
        complete=bool(state.get("complete", False)),
        tail_error=str(state.get("tail_error", "")),
    )
