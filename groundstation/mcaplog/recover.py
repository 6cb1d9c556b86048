"""Salvage a log whose writer died: every complete chunk into a valid, indexed MCAP file.

A writer killed mid-flight leaves a file with no summary and no footer, maybe with half a chunk
at the end. The mcap library's indexed reader (`mcap.reader.make_reader`) returns nothing for
such a file; a streaming read (`mcap.stream_reader.StreamReader`) gets every record up to the
first damaged one. `recover` copies those records (header profile, schemas, channels, metadata,
messages with their log/publish times and sequence numbers) into a new file written with the
mcap writer, which adds the chunk indexes, statistics and footer. Pure apart from the two files.

`check_mcap` refuses (`NotMcapError`) a file that is not MCAP at all (it does not start with the
MCAP magic): a truncated or corrupt MCAP is recoverable, NOTES.txt is not. `recover` writes
nothing when nothing is recoverable (it writes a temporary file beside the output and renames it
only once it holds messages). `is_complete` is a cheap test (the file ends with the MCAP magic);
`usable_log` is what the commands call before reading: it returns the path itself for a complete
file and a recovered copy (in a temporary directory unless told where) for a broken one, with a
note for the user.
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

from groundstation.mcaplog import fastjson
from groundstation.mcaplog.errors import McapLogError, NotMcapError
from groundstation.mcaplog.scan import TRUNCATION_ERRORS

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
    corrupt_messages: int = 0  # dropped: their payload was not a JSON object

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
        if self.corrupt_messages:
            out.append(f"corrupt messages dropped: {self.corrupt_messages} (payload not JSON)")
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


def check_mcap(path: str | os.PathLike[str]) -> Path:
    """`path` if it is a file that starts with the MCAP magic (complete or not); otherwise
    `McapLogError` (no such file, a directory) or `NotMcapError` (not MCAP at all), saying what
    the file is and what to give instead."""
    p = Path(path)
    if not p.exists():
        raise McapLogError(f"no such log file: {p}")
    if not p.is_file():
        raise McapLogError(f"{p} is not a file; give an MCAP log (.mcap)")
    with open(p, "rb") as f:
        head = f.read(len(MAGIC))
    if head == MAGIC:
        return p
    if MAGIC.startswith(head):  # b"" included: the writer died before its first record
        raise McapLogError(
            f"{p} holds {len(head)} bytes, cut short inside the MCAP magic: nothing to read "
            "or recover"
        )
    raise NotMcapError(
        f"{p} is not an MCAP log: it does not start with the MCAP magic (\\x89MCAP0\\r\\n; "
        f"it starts with {head!r}). Give a log written by groundstation or firmware-emu "
        "(logs/*.mcap)"
    )


def _salvaged(path: Path, state: dict[str, Any]) -> Iterator[Any]:
    with open(path, "rb") as f:
        it = iter(StreamReader(f, record_size_limit=1 << 30).records)
        while True:
            try:
                record = next(it)
            except StopIteration:
                return
            except TRUNCATION_ERRORS as exc:
                state["tail_error"] = f"{exc!r} at about byte {f.tell()}"
                return
            yield record


def recover(
    src: str | os.PathLike[str], dst: str | os.PathLike[str], chunk_size: int = 1 << 20
) -> RecoveryReport:
    """Copy every complete record of `src` into a new indexed MCAP file `dst`.

    `McapLogError` (and nothing written) if `src` is not MCAP (`NotMcapError`) or holds no
    complete message."""
    source, output = Path(src), Path(dst)
    if source.resolve() == output.resolve():
        raise McapLogError(f"recover: output {output} is the input; give another -o path")
    check_mcap(source)
    if output.is_dir():
        raise McapLogError(f"recover: output {output} is a directory; give a file path")
    output.parent.mkdir(parents=True, exist_ok=True)
    part = output.with_name(f".{output.name}.{os.getpid()}.part")  # renamed once it is good
    try:
        report = _copy(source, part, output, chunk_size)
    except BaseException:
        part.unlink(missing_ok=True)
        raise
    if report.messages == 0:
        part.unlink(missing_ok=True)
        why = f" (the read stopped: {report.tail_error})" if report.tail_error else ""
        raise McapLogError(
            f"recover: {source} holds no complete message: nothing to recover{why}; "
            f"nothing was written to {output}"
        )
    os.replace(part, output)
    return report


def _copy(source: Path, part: Path, output: Path, chunk_size: int) -> RecoveryReport:
    state: dict[str, Any] = {}
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    json_channels: set[int] = set()
    complete = False
    n = 0
    first: int | None = None
    last: int | None = None
    with open(part, "wb") as out:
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
                    if rec.message_encoding == "json":
                        json_channels.add(rec.id)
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
                if rec.channel_id in json_channels and not _is_json_object(rec.data):
                    state["corrupt"] = state.get("corrupt", 0) + 1
                    continue  # damaged inside an intact record: readers would refuse it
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
        corrupt_messages=int(state.get("corrupt", 0)),
    )


def _is_json_object(data: bytes) -> bool:
    try:
        return type(fastjson.loads(data)) is dict
    except ValueError:
        return False


def default_output(src: str | os.PathLike[str]) -> Path:
    """`BROKEN.mcap` → `BROKEN.recovered.mcap` beside it."""
    p = Path(src)
    return p.with_name(p.stem + ".recovered.mcap")


def usable_log(
    path: str | os.PathLike[str], workdir: str | os.PathLike[str] | None = None
) -> tuple[Path, RecoveryReport | None]:
    """`path` if the log is complete; otherwise a recovered copy and its report."""
    p = check_mcap(path)
    if is_complete(p):
        return p, None
    d = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="quadlink-rec-"))
    try:
        report = recover(p, d / (p.stem + ".recovered.mcap"))
    except McapLogError:
        if workdir is None:
            d.rmdir()  # nothing was written in it
        raise
    return report.output, report
