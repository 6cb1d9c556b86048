"""`McapRecordWriter(background=True)`: chunks compressed and written on a worker thread give
the library's bytes all the same, and `flush` returns only once everything is in the stream."""

from __future__ import annotations

import io
import random
import threading

import pytest
from mcap.writer import CompressionType, Writer

from groundstation.mcaplog.records import McapRecordWriter
from groundstation.mcaplog.writer import LogWriter
from tests.groundstation.mcaplog.test_mcaplog_speed import _drive
from tests.support.mcap_samples import SAMPLES


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4])
@pytest.mark.parametrize("chunk_size", [1, 4096, 1 << 20])
def test_background_chunks_are_the_librarys_bytes(
    compression: CompressionType, chunk_size: int
) -> None:
    ref, fast = io.BytesIO(), io.BytesIO()
    _drive(Writer(ref, chunk_size=chunk_size, compression=compression), random.Random(7))
    _drive(McapRecordWriter(fast, chunk_size, compression, background=True), random.Random(7))
    assert fast.getvalue() == ref.getvalue()


class _SlowStream(io.BytesIO):
    """A stream whose writes take a while and note the thread that made them."""

    def __init__(self) -> None:
        super().__init__()
        self.threads: set[str] = set()
        self.gate = threading.Event()

    def write(self, data: bytes) -> int:  # type: ignore[override]
        self.threads.add(threading.current_thread().name)
        if threading.current_thread() is not threading.main_thread():
            self.gate.wait(5.0)
        return super().write(data)


def test_flush_waits_for_the_worker_and_metadata_keeps_its_place() -> None:
    s = _SlowStream()
    w = McapRecordWriter(s, 64, CompressionType.ZSTD, background=True)
    w.start(profile="p", library="l")
    cid = w.register_channel("/a", "json", w.register_schema("A", "jsonschema", b"{}"))
    for i in range(10):
        w.add_message(cid, i, b'{"x":%d}' % i, i, i + 1)  # every one ends a chunk
    w.add_metadata("m", {"k": "v"})
    assert s.tell() < 100  # the header only: the chunks wait for the worker
    s.gate.set()
    w.flush()
    n = s.tell()
    assert n > 400 and any(t.startswith("mcap-chunks") for t in s.threads)
    w.finish()
    ref = io.BytesIO()
    r = Writer(ref, chunk_size=64, compression=CompressionType.ZSTD)
    r.start(profile="p", library="l")
    rc = r.register_channel("/a", "json", r.register_schema("A", "jsonschema", b"{}"))
    for i in range(10):
        r.add_message(rc, i, b'{"x":%d}' % i, i, i + 1)
    r.add_metadata("m", {"k": "v"})
    r.finish()
    assert s.getvalue() == ref.getvalue()


def test_a_failed_background_write_is_raised_to_the_writer() -> None:
    class Broken(io.BytesIO):
        def write(self, data: bytes) -> int:  # type: ignore[override]
            if threading.current_thread() is not threading.main_thread():
                raise OSError("disk full")
            return super().write(data)

    w = McapRecordWriter(Broken(), 16, CompressionType.ZSTD, background=True)
    w.start()
    cid = w.register_channel("/a", "json", w.register_schema("A", "jsonschema", b"{}"))
    w.add_message(cid, 1, b"{}" * 20, 1, 1)
    with pytest.raises(OSError, match="disk full"):
        w.flush()


def test_log_writer_in_background_reads_back(tmp_path: object) -> None:
    from pathlib import Path

    from groundstation.mcaplog.reader import read_messages

    path = Path(str(tmp_path)) / "bg.mcap"
    imu = SAMPLES["quadlink.ImuSample"]
    with LogWriter(path, chunk_size=512, background=True) as w:
        for k in range(300):
            w.write("/quad1/imu", k * 1000, dict(imu, t=k * 1e-6))
    got = list(read_messages(path))
    assert len(got) == 300
