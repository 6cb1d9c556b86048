"""Salvage a log whose writer died: every complete chunk into a valid, indexed MCAP file.

A writer killed mid-flight leaves a file with no summary and no footer, maybe with half a chunk
at the end. The mcap library's indexed reader (`mcap.reader.make_reader`) returns nothing for
such a file; a streaming read (`mcap.stream_reader.StreamReader`) gets every record up to the
first damaged one. `recover` copies those records (header profile, schemas, channels, metadata,
messages with their log/publish times and sequence numbers) into a new file written with the
mcap writer, which adds the chunk indexes, statistics and footer. Pure apart from the two files.

`is_complete` is a cheap test (the file ends with the MCAP magic); `usable_log` is what the
commands call before reading: it returns the path itself for a complete file and a recovered
copy (in a temporary directory unless told where) for a broken one, with a note for the user.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from groundstation.mcaplog.errors import McapLogError
from groundstation.mcaplog.reader import _TRUNCATION_ERRORS

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class RecoveryReport:
    source: Path
    output: Path
    was_complete: bool  # the source had its footer: nothing needed saving
    messages: int  # messages written to the output
    channels: int
    first_ns: int | None
    last_ns: int | None
    bytes_read: int  # size of the source
    tail_error: str  # why the streaming read stopped ("" if it reached the footer)

    @property
    def span_s(self) -> float:
        if self.first_ns is None or self.last_ns is None:
            return 0.0
        return (self.last_ns - self.first_ns) / 1e9

    def lines(self) -> list[str]:
        state = "complete (footer present)" if self.was_complete else "incomplete (no footer)"
        out = [
            f"source:    {self.source} ({self.bytes_read} bytes, {state})",
            f"recovered: {self.messages} messages on {self.channels} channels, "
            f"{self.span_s:.3f} s of log time -> {self.output}",
        ]
        if self.tail_error:
            out.append(f"damaged tail dropped: {self.tail_error}")
        return out


def is_complete(path: str | os.PathLike[str]) -> bool:
    """True if the file starts and ends with the MCAP magic (the writer finished it)."""
    p = Path(path)
    size = p.stat().st_size
    if size < 2 * len(MAGIC):
        return False
    with open(p, "rb") as f:
        head = f.read(len(MAGIC))
        f.seek(size - len(MAGIC))
        tail = f.read(len(MAGIC))
    return head == MAGIC and tail == MAGIC


def _salvaged(path: Path, state: dict[str, Any]) -> Iterator[Any]:
    with open(path, "rb") as f:
        it = iter(StreamReader(f, record_size_limit=1 << 30).records)
        while True:
            try:
                record = next(it)
            except StopIteration:
                return
            except _TRUNCATION_ERRORS as exc:
                state["tail_error"] = repr(exc)
                return
            yield record


def recover(
    src: str | os.PathLike[str], dst: str | os.PathLike[str], chunk_size: int = 1 << 20
) -> RecoveryReport:
    """Copy every complete record of `src` into a new indexed MCAP file `dst`."""
    source, output = Path(src), Path(dst)
    if source.resolve() == output.resolve():
        raise McapLogError(f"recover: output {output} is the input; give another -o path")
    if not source.is_file():
        raise McapLogError(f"recover: no such log file: {source}")
    state: dict[str, Any] = {}
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    complete = False
    n = 0
    first: int | None = None
    last: int | None = None
    with open(output, "wb") as out:
        w = Writer(out, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        started = False
        for rec in _salvaged(source, state):
            if isinstance(rec, Header):
                w.start(profile=rec.profile, library=rec.library or "quadlink-recover")
                started = True
                continue
            if not started:
                w.start(profile="", library="quadlink-recover")
                started = True
            if isinstance(rec, Schema):
                if rec.id not in schema_ids:
                    schema_ids[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
            elif isinstance(rec, Channel):
                if rec.id not in channel_ids:
                    channel_ids[rec.id] = w.register_channel(
                        topic=rec.topic,
                        message_encoding=rec.message_encoding,
                        schema_id=schema_ids.get(rec.schema_id, 0),
                        metadata=dict(rec.metadata),
                    )
            elif isinstance(rec, Message):
                cid = channel_ids.get(rec.channel_id)
                if cid is None:
                    continue  # its channel record was lost: nothing can decode it
                w.add_message(
                    channel_id=cid,
                    log_time=rec.log_time,
                    data=rec.data,
                    publish_time=rec.publish_time,
                    sequence=rec.sequence,
                )
                n += 1
                first = rec.log_time if first is None else min(first, rec.log_time)
                last = rec.log_time if last is None else max(last, rec.log_time)
            elif isinstance(rec, Metadata):
                w.add_metadata(rec.name, dict(rec.metadata))
            elif isinstance(rec, Footer):
                complete = True
        if not started:
            w.start(profile="", library="quadlink-recover")
        w.finish()
    return RecoveryReport(
        source=source,
        output=output,
        was_complete=complete,
        messages=n,
        channels=len(channel_ids),
        first_ns=first,
        last_ns=last,
        bytes_read=source.stat().st_size,
        tail_error=str(state.get("tail_error", "")),
    )


def default_output(src: str | os.PathLike[str]) -> Path:
    """`BROKEN.mcap` → `BROKEN.recovered.mcap` beside it."""
    p = Path(src)
    return p.with_name(p.stem + ".recovered.mcap")


def usable_log(
    path: str | os.PathLike[str], workdir: str | os.PathLike[str] | None = None
) -> tuple[Path, RecoveryReport | None]:
    """`path` if the log is complete; otherwise a recovered copy and its report."""
    p = Path(path)
    if not p.is_file():
        raise McapLogError(f"no such log file: {p}")
    if is_complete(p):
        return p, None
    d = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="quadlink-rec-"))
    report = recover(p, d / (p.stem + ".recovered.mcap"))
    return report.output, report
