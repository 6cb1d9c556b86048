"""Read quadlink MCAP logs back: decoded messages, a per-channel summary, the metadata.

Reading is sequential (`mcap.stream_reader.StreamReader`), in file order, so it works the
same on a finished file and on one whose writer crashed or is still open (no summary, no
footer, maybe a half-written record at the end): with `allow_truncated=True` (the default) the
messages up to the last complete chunk are returned and the damaged tail is ignored.
Messages come in file order, which is write order; sort by `log_time_ns` if you need to.

Speed: the default `backend="fast"` parses records with `scan.fast_records` (`struct` over
each decompressed chunk, no `Message` objects) and decodes JSON with `fastjson` (orjson); it
yields the same messages as the library's `StreamReader`, which `backend="mcap"` still uses
(with stdlib json) for cross-checks and benchmarks. A chunk's messages come only once the whole
chunk has been read and decompressed, as with the library. `metadata_records` and
`read_metadata` open no chunk at all (`scan.top_level_records`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from functools import partial
from typing import IO, Any, Literal

from mcap.opcode import Opcode
from mcap.records import Channel, Footer, Header, McapRecord, Metadata, Schema

from groundstation.mcaplog import fastjson
from groundstation.mcaplog.errors import McapLogError
from groundstation.mcaplog.scan import TRUNCATION_ERRORS as _TRUNCATION_ERRORS
from groundstation.mcaplog.scan import RawMessage, record_parser, top_level_records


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
RUN_METADATA = "quadlink"  # the metadata record `LogWriter(metadata=...)` writes

_Scan = Callable[[IO[bytes]], Iterator[McapRecord | RawMessage]]


def _records(
    path: str | os.PathLike[str], allow_truncated: bool, state: dict[str, Any], scan: _Scan
) -> Iterator[McapRecord | RawMessage]:
    with open(path, "rb") as f:
        try:  # the consumer's own exceptions never come in here, only the reader's
            yield from scan(f)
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
) -> Iterator[tuple[Channel, str, RawMessage]]:
    """(channel, schema name, message) of the wanted topics; the header's profile, channels
    and whether the footer was seen go into `state`."""
    wanted = None if topics is None else set(topics)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    # channel id -> (channel, schema name), or None for an unwanted topic; rebuilt whenever a
    # schema or channel record comes (a later schema record can name an earlier channel's)
    resolved: dict[int, tuple[Channel, str] | None] = {}
    scan = record_parser(backend)
    for record in _records(path, allow_truncated, state, scan):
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


@dataclass(frozen=True)
class MetadataRecord:
    """One metadata record of a log: its name (`RUN_METADATA`, `clock.CLOCK_METADATA`, ...)
    and its string key-values."""

    name: str
    values: dict[str, str]


_metadata_scan: _Scan = partial(top_level_records, opcodes=(Opcode.METADATA,))


def metadata_records(
    path: str | os.PathLike[str], *, allow_truncated: bool = True
) -> list[MetadataRecord]:
    """Every metadata record of a log, in file order. Only the records outside chunks are read
    (chunks are sought past unopened), so this is cheap on a long log, and needs no summary:
    a log whose writer crashed or is still open gives the records before the damage."""
    return list(_metadata(path, allow_truncated))


def _metadata(path: str | os.PathLike[str], allow_truncated: bool) -> Iterator[MetadataRecord]:
    for r in _records(path, allow_truncated, {}, _metadata_scan):
        if isinstance(r, Metadata):
            yield MetadataRecord(r.name, dict(r.metadata))


def read_metadata(
    path: str | os.PathLike[str], name: str = RUN_METADATA, *, allow_truncated: bool = True
) -> dict[str, str]:
    """The key-values of the log's first metadata record called `name` (by default the run's:
    scenario, seed, faults, restarts, ...); {} when it has none. Values are strings as
    written: `float(read_metadata(p).get("fault_offset_s", "0"))`."""
    for rec in _metadata(path, allow_truncated):  # it stops reading at the first
        if rec.name == name:
            return rec.values
    return {}
