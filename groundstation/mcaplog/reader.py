"""Read quadlink MCAP logs back: decoded messages and a per-channel summary.

Reading is sequential (`mcap.stream_reader.StreamReader`), in file order, so it works the
same on a finished file and on one whose writer crashed or is still open (no summary, no
footer, maybe a half-written record at the end): with `allow_truncated=True` (the default) the
messages up to the last complete chunk are returned and the damaged tail is ignored.
Messages come in file order, which is write order; sort by `log_time_ns` if you need to.
"""

from __future__ import annotations

import json
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader

from groundstation.mcaplog.topics import McapLogError

try:  # zstandard raises its own error type on a truncated chunk
    from zstandard import ZstdError as _ZstdError
except ImportError:  # pragma: no cover
    _ZstdError = McapError  # type: ignore[assignment,misc]

_TRUNCATION_ERRORS = (McapError, struct.error, _ZstdError, EOFError, ValueError, MemoryError)


@dataclass(frozen=True)
class LoggedMessage:
    topic: str
    log_time_ns: int
    data: dict[str, Any]
    schema_name: str
    publish_time_ns: int = 0
    sequence: int = 0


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


def _records(
    path: str | os.PathLike[str], allow_truncated: bool, state: dict[str, Any]
) -> Iterator[Any]:
    with open(path, "rb") as f:
        reader = StreamReader(f, record_size_limit=1 << 30)
        it = iter(reader.records)
        while True:
            try:
                record = next(it)
            except StopIteration:
                return
            except _TRUNCATION_ERRORS as exc:
                if not allow_truncated:
                    raise McapLogError(f"{path}: unreadable or truncated MCAP ({exc})") from exc
                state["tail_error"] = repr(exc)
                return
            yield record


def _iter(
    path: str | os.PathLike[str],
    topics: Iterable[str] | None,
    allow_truncated: bool,
    state: dict[str, Any],
) -> Iterator[tuple[Channel, str, Message]]:
    wanted = None if topics is None else set(topics)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in _records(path, allow_truncated, state):
        if isinstance(record, Header):
            state["profile"] = record.profile
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
            schema = schemas.get(record.schema_id)
            state.setdefault("channels", {})[record.topic] = (
                schema.name if schema else "",
                record.message_encoding,
            )
        elif isinstance(record, Message):
            ch = channels.get(record.channel_id)
            if ch is None:
                raise McapLogError(f"{path}: message on unknown channel {record.channel_id}")
            if wanted is not None and ch.topic not in wanted:
                continue
            schema = schemas.get(ch.schema_id)
            yield ch, schema.name if schema else "", record
        elif isinstance(record, Footer):
            state["complete"] = True


def read_messages(
    path: str | os.PathLike[str],
    topics: Iterable[str] | None = None,
    *,
    allow_truncated: bool = True,
) -> Iterator[LoggedMessage]:
    """Decoded messages of `topics` (all if None), in file order."""
    state: dict[str, Any] = {}
    for ch, schema_name, msg in _iter(path, topics, allow_truncated, state):
        if ch.message_encoding != "json":
            raise McapLogError(f"{ch.topic}: cannot decode message encoding {ch.message_encoding}")
        yield LoggedMessage(
            topic=ch.topic,
            log_time_ns=msg.log_time,
            data=json.loads(msg.data),
            schema_name=schema_name,
            publish_time_ns=msg.publish_time,
            sequence=msg.sequence,
        )


def summary(path: str | os.PathLike[str], *, allow_truncated: bool = True) -> LogSummary:
    """Channels (topic, schema name, encoding, message count, time span) of a log."""
    state: dict[str, Any] = {}
    counts: dict[str, ChannelSummary] = {}
    total = 0
    for ch, schema_name, msg in _iter(path, None, allow_truncated, state):
        cs = counts.get(ch.topic)
        if cs is None:
            cs = counts[ch.topic] = ChannelSummary(ch.topic, schema_name, ch.message_encoding)
        cs.count += 1
        cs.first_ns = msg.log_time if cs.first_ns is None else min(cs.first_ns, msg.log_time)
        cs.last_ns = msg.log_time if cs.last_ns is None else max(cs.last_ns, msg.log_time)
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
