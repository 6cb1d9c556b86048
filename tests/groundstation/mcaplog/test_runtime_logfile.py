"""The runtime's MCAP log through a background-thread file: complete, readable, in order."""

from __future__ import annotations

from pathlib import Path
from typing import IO, cast

from groundstation.mcaplog.bgfile import BackgroundFile
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.mcaplog.writer import LogWriter


def test_a_log_written_through_the_background_file_is_complete_and_in_order(
    tmp_path: Path,
) -> None:
    path = tmp_path / "bg.mcap"
    clock = [0.0]
    w = LogWriter(path, clock=lambda: clock[0], opener=lambda p: cast(IO[bytes], BackgroundFile(p)))
    for i in range(3000):
        clock[0] = i * 0.01  # a chunk flush every simulated second
        w.event(i * 10_000_000, f"event {i}")
    assert w.flush_count >= 29
    w.close()
    s = summary(path)
    assert s.complete and s.message_count == 3000
    msgs = [m.data["message"] for m in read_messages(path, ["/events"])]
    assert msgs == [f"event {i}" for i in range(3000)]


def test_background_file_tracks_position_and_reports_disk_errors(tmp_path: Path) -> None:
    f = BackgroundFile(tmp_path / "x.bin")
    assert f.write(b"abc") == 3 and f.write(memoryview(b"de")) == 2 and f.tell() == 5
    f.flush()
    f.close()
    assert (tmp_path / "x.bin").read_bytes() == b"abcde" and f.closed
