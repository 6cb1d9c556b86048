"""MCAP recovery and reading fuzzed on real logs cut and corrupted at every offset class.

A log written by the real `LogWriter` (several chunks, their message indexes, metadata, the
summary section, the footer) is truncated, bit-flipped, overwritten or given a huge length field
at an offset inside one class of record (`CLASSES`), chosen by hypothesis. Whatever the damage:

- `recover` either writes a valid, indexed MCAP (read back strictly, and by the mcap library's
  indexed reader) holding no more messages than the original, or raises `McapLogError` and
  writes nothing;
- the reading path of `log info` / `replay` (`usable_log`, `summary`, `read_messages`) raises
  nothing but `McapLogError`.

Any other exception is a finding. Hypothesis rather than atheris: the inputs here are
structured (a class of record, an offset in it, a mutation), which a strategy draws directly and
shrinks to the smallest failing case; coverage guidance buys little over that on a reader whose
branches are the record types, and atheris would be a native dependency more for CI.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from groundstation.mcaplog.errors import McapLogError, NotMcapError
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.mcaplog.recover import MAGIC, recover, usable_log
from groundstation.mcaplog.writer import LogWriter

OPCODE_CLASS = {
    0x01: "header",
    0x02: "footer",
    0x03: "summary",  # schema
    0x04: "summary",  # channel
    0x06: "chunk",
    0x07: "message_index",
    0x08: "summary",  # chunk index
    0x0B: "summary",  # statistics
    0x0C: "metadata",
    0x0D: "summary",  # metadata index
    0x0E: "summary",  # summary offset
    0x0F: "data_end",
}
CLASSES = ("magic", "header", "chunk", "message_index", "metadata", "data_end", "summary",
           "footer")  # fmt: skip
MUTATIONS = ("truncate", "bitflip", "overwrite", "huge_length", "zero_length")


def _write_log(path: Path) -> int:
    """A real log: several chunks (small chunk size), two vehicles' topics, metadata, events."""
    clock = [0.0]
    n = 0
    with LogWriter(
        path, chunk_size=4096, clock=lambda: clock[0], metadata={"source": "fuzz", "seed": "3"}
    ) as w:
        w.clock_origin(12.5)
        for k in range(400):
            t = k * 0.01
            for name in ("quad1", "quad2"):
                w.write(f"/{name}/imu", int(t * 1e9), {"t": t, "roll": 0.01 * k, "pitch": 0.0,
                        "yaw": 0.0, "p": 0.0, "q": 0.0, "r": float(k)})  # fmt: skip
                n += 1
            if k % 100 == 0:
                w.event(int(t * 1e9), f"event {k}")
                n += 1
            clock[0] = t * 3.0  # the ~1 s flush timer ends chunks as well as the size
    return n


def _records(data: bytes) -> list[tuple[str, int, int]]:
    """(class, start, end) of the magic and every record of a valid file, in order."""
    out = [("magic", 0, len(MAGIC))]
    off = len(MAGIC)
    while off + 9 <= len(data) - len(MAGIC):
        opcode, length = struct.unpack_from("<BQ", data, off)
        out.append((OPCODE_CLASS.get(opcode, "summary"), off, off + 9 + length))
        off += 9 + length
    out.append(("magic", len(data) - len(MAGIC), len(data)))
    return out


class RealLog(tuple):  # type: ignore[type-arg]
    """(bytes, message count, records), with a short repr for hypothesis' reports."""

    def __repr__(self) -> str:
        return f"<real log: {len(self[0])} bytes, {self[1]} messages, {len(self[2])} records>"


@pytest.fixture(scope="module")
def real_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, int, list]:
    path = tmp_path_factory.mktemp("fuzz") / "real.mcap"
    n = _write_log(path)
    data = path.read_bytes()
    recs = _records(data)
    found = {c for c, _, _ in recs}
    assert set(CLASSES) <= found, f"the log lacks {set(CLASSES) - found}"
    assert sum(c == "chunk" for c, _, _ in recs) >= 3
    return RealLog((data, n, recs))


def _mutate(data: bytes, start: int, end: int, rel: float, how: str, byte: int) -> bytes:
    off = start + min(int(rel * (end - start)), end - start - 1)
    b = bytearray(data)
    if how == "truncate":
        return bytes(b[:off])
    if how == "bitflip":
        b[off] ^= 1 << (byte % 8)
    elif how == "overwrite":
        b[off : off + 16] = bytes((byte + 37 * i) & 0xFF for i in range(16))[: len(b) - off]
    elif how in ("huge_length", "zero_length"):
        # a record's length field (or, in the magic, 8 bytes there)
        at = start + 1 if end - start > 9 and start >= len(MAGIC) else off
        field = b"\xff" * 8 if how == "huge_length" else b"\x00" * 8
        b[at : at + 8] = field[: max(0, min(8, len(b) - at))]
    return bytes(b)


@pytest.mark.slow  # ~7 s for 300 examples (QUADLINK_FUZZ_EXAMPLES=5000: ~2 min, 0 findings)
@settings(
    max_examples=int(os.environ.get("QUADLINK_FUZZ_EXAMPLES", "300")),  # CI: ~10 s
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    cls=st.sampled_from(CLASSES),
    which=st.integers(0, 1000),
    rel=st.floats(0.0, 1.0, allow_nan=False),
    how=st.sampled_from(MUTATIONS),
    byte=st.integers(0, 255),
)
def test_recovery_and_reading_raise_only_mcaplog_errors(
    real_log: tuple[bytes, int, list],
    tmp_path: Path,
    cls: str,
    which: int,
    rel: float,
    how: str,
    byte: int,
) -> None:
    data, n_messages, recs = real_log
    spans = [(s, e) for c, s, e in recs if c == cls]
    start, end = spans[which % len(spans)]
    broken = _mutate(data, start, end, rel, how, byte)
    src = tmp_path / f"broken-{cls}-{how}.mcap"
    src.write_bytes(broken)
    dst = tmp_path / "out" / "fixed.mcap"
    dst.unlink(missing_ok=True)
    try:
        report = recover(src, dst)
    except McapLogError:
        assert not dst.exists(), "a refused recovery wrote its output"
        assert not list(dst.parent.glob(".*.part")), "a refused recovery left its temporary file"
    else:
        assert 0 < report.messages <= n_messages
        back = list(read_messages(dst, allow_truncated=False))
        assert len(back) == report.messages
        with dst.open("rb") as f:
            stats = make_reader(f).get_summary()
        assert stats is not None and stats.statistics is not None
        assert stats.statistics.message_count == report.messages
    try:
        usable, _ = usable_log(src, tmp_path / "work")
        s = summary(usable)
        got = sum(1 for _ in read_messages(usable))
        assert got == s.message_count <= n_messages
    except McapLogError:
        pass


def test_files_that_are_not_mcap_are_refused_and_nothing_is_written(tmp_path: Path) -> None:
    for name, content in (("notes.txt", b"hello\n"), ("random.bin", bytes(range(256)) * 20)):
        src = tmp_path / name
        src.write_bytes(content)
        with pytest.raises(NotMcapError, match="not an MCAP log"):
            recover(src, tmp_path / "x.mcap")
        with pytest.raises(NotMcapError, match="not an MCAP log"):
            usable_log(src, tmp_path)
        assert not (tmp_path / "x.mcap").exists()


def test_a_log_cut_inside_its_magic_or_before_any_message_has_nothing_to_recover(
    real_log: tuple[bytes, int, list], tmp_path: Path
) -> None:
    data, _, recs = real_log
    first_chunk = next(s for c, s, _ in recs if c == "chunk")
    for cut in (0, 5, len(MAGIC), first_chunk + 20):
        src = tmp_path / f"cut{cut}.mcap"
        src.write_bytes(data[:cut])
        dst = tmp_path / f"cut{cut}.recovered.mcap"
        with pytest.raises(McapLogError, match="nothing to"):
            recover(src, dst)
        assert not dst.exists()
