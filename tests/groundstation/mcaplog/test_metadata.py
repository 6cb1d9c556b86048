"""groundstation.mcaplog's metadata reader: what `LogWriter` writes as metadata comes back
typed, from finished, open, cut and damaged logs alike, without opening a chunk."""

from __future__ import annotations

import pathlib
from typing import Literal

import pytest
from mcap.reader import make_reader

from groundstation.mcaplog import (
    RUN_METADATA,
    LogWriter,
    McapLogError,
    MetadataRecord,
    metadata_records,
    read_messages,
    read_metadata,
)
from groundstation.mcaplog.clock import CLOCK_METADATA, ClockOrigin
from tests.support.clock import FakeClock

RUN = {"scenario": "hover", "seed": "3", "faults": "outage@1.5s+1s:quad1 loss=5%",
       "fault_offset_s": "12.5", "restarts": "1"}  # fmt: skip


Backend = Literal["fast", "mcap"]


def _log(path: pathlib.Path, backend: Backend = "fast") -> ClockOrigin:
    """A log with the run's metadata, a chunk, the clock's record, and more chunks."""
    clock = FakeClock()
    with LogWriter(path, metadata=RUN, flush_interval_s=1.0, clock=clock, backend=backend) as w:
        for k in range(20):
            clock.t = k * 0.5  # a chunk every 2 messages
            w.write("/quad1/motors", k * 10_000_000, {"pulses_us": [1100.0 + k] * 4})
            if k == 5:
                origin = w.clock_origin(123.25)
    return origin


@pytest.mark.parametrize("backend", ["fast", "mcap"])
def test_metadata_written_by_the_writer_reads_back(
    tmp_path: pathlib.Path, backend: Backend
) -> None:
    path = tmp_path / "run.mcap"
    origin = _log(path, backend)
    records = metadata_records(path)
    assert records == [MetadataRecord(RUN_METADATA, RUN),
                       MetadataRecord(CLOCK_METADATA, origin.metadata())]  # fmt: skip
    assert read_metadata(path) == RUN
    assert float(read_metadata(path)["fault_offset_s"]) == 12.5
    assert ClockOrigin.parse(read_metadata(path, CLOCK_METADATA)) == origin
    assert read_metadata(path, "no such record") == {}
    # the same as the library's reader finds through the summary's metadata index
    with path.open("rb") as f:
        lib = [MetadataRecord(m.name, dict(m.metadata)) for m in make_reader(f).iter_metadata()]
    assert lib == records


def test_a_log_without_metadata_has_none(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "bare.mcap"
    with LogWriter(path) as w:
        w.write("/quad1/motors", 0, {"pulses_us": [1000.0] * 4})
    assert metadata_records(path) == []
    assert read_metadata(path) == {}


def test_an_open_log_gives_its_metadata(tmp_path: pathlib.Path) -> None:
    """No summary and no footer yet (the writer is running, or crashed): the records are read
    from the file itself."""
    path = tmp_path / "live.mcap"
    w = LogWriter(path, metadata=RUN)
    try:
        w.write("/quad1/motors", 0, {"pulses_us": [1000.0] * 4})
        w.flush()
        assert read_metadata(path) == RUN
    finally:
        w.close()


def test_a_log_cut_anywhere_gives_a_prefix_of_its_records(tmp_path: pathlib.Path) -> None:
    full = tmp_path / "full.mcap"
    _log(full)
    expected = metadata_records(full)
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    seen = set()
    for n in range(0, len(data), max(1, len(data) // 200)):
        cut.write_bytes(data[:n])
        got = metadata_records(cut)
        assert got == expected[: len(got)]
        seen.add(len(got))
    assert seen == {0, 1, 2}  # each record appears once the cut passes it
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(McapLogError, match="truncated"):
        metadata_records(cut, allow_truncated=False)


def test_a_damaged_chunk_hides_no_metadata(tmp_path: pathlib.Path) -> None:
    """Chunks are sought past, not opened: one whose compressed data is garbage ends the
    messages early but not the metadata after it."""
    path = tmp_path / "run.mcap"
    origin = _log(path)
    with path.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes  # type: ignore[union-attr]
    first = chunks[0]
    data = bytearray(path.read_bytes())
    mid = first.chunk_start_offset + first.chunk_length - 8
    data[mid - 16 : mid] = b"\xff" * 16  # inside the first chunk's compressed records
    path.write_bytes(bytes(data))
    assert len(list(read_messages(path))) < 20
    assert metadata_records(path)[-1] == MetadataRecord(CLOCK_METADATA, origin.metadata())
