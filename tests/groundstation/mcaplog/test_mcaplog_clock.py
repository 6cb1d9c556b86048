"""Logs of different processes on one clock: the `clock` metadata record, read back and used.

The real pair (runtime + `firmware-emu serve`) is checked end to end in
tests/system/test_headless_flight.py: the emulator's motors stop after, and just after, the
station's KILL frame.
"""

from __future__ import annotations

import pathlib
import time

import pytest

from groundstation.mcaplog.clock import ClockOrigin, read_clock
from groundstation.mcaplog.payloads import pose_in_frame, vehicle_state
from groundstation.mcaplog.writer import LogWriter
from groundstation.replay.client import Timeline
from tests.support.clock import FakeClock


def test_the_origin_is_written_and_read_back_also_from_a_crashed_log(
    tmp_path: pathlib.Path,
) -> None:
    path = tmp_path / "gs.mcap"
    t0 = time.monotonic() - 2.0  # this log's zero, two seconds ago
    clock = FakeClock()
    with LogWriter(path, flush_interval_s=1.0, clock=clock) as w:
        w.write("/quad1/motors", 0, {"pulses_us": [1000.0] * 4})
        origin = w.clock_origin(t0)
        for k in range(1, 40):
            clock.t = k * 0.25
            w.write("/quad1/motors", k, {"pulses_us": [1100.0] * 4})
    assert origin.monotonic_ns == round(t0 * 1e9)
    assert abs(origin.unix_ns - (time.time_ns() - 2e9)) < 0.5e9  # the wall clock 2 s ago
    assert read_clock(path) == origin
    cut = tmp_path / "cut.mcap"  # no summary, a partial record at the end
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert read_clock(cut) == origin
    bare = tmp_path / "bare.mcap"
    with LogWriter(bare) as w:
        w.write("/quad1/motors", 0, {"pulses_us": [1000.0] * 4})
    assert read_clock(bare) is None


def test_shift_uses_the_monotonic_clock_within_a_boot_and_the_unix_clock_across() -> None:
    a = ClockOrigin(monotonic_ns=5_000_000_000, unix_ns=1_000_000_000_000, boot_id="b1")
    b = ClockOrigin(monotonic_ns=5_480_000_000, unix_ns=1_000_470_000_000, boot_id="b1")
    assert b.shift_ns(a) == 480_000_000  # b's t = 0 came 0.48 s after a's
    other_boot = ClockOrigin(monotonic_ns=9, unix_ns=1_000_470_000_000, boot_id="b2")
    assert other_boot.shift_ns(a) == 470_000_000
    assert ClockOrigin.parse({"unix_origin_ns": "1"}) is None
    assert ClockOrigin.parse(a.metadata()) == a


def _pair(tmp: pathlib.Path, late_s: float, with_clock: bool) -> list[pathlib.Path]:
    """An emulator log and a station log whose clocks start ``late_s`` apart: the station
    starts later, so the same instant is ``late_s`` less on its clock. Truth: z = 0.1 t_emu."""
    emu, gs = tmp / "emu.mcap", tmp / "gs.mcap"
    base = time.monotonic()
    with LogWriter(emu) as w:
        if with_clock:
            w.clock_origin(base)
        for k in range(501):
            t = k / 50
            p = (0.0, 0.0, 0.1 * t)
            w.write("/quad1/truth/state", round(t * 1e9),
                    vehicle_state(t, p, (0, 0, 0.1), (0, 0, 0), (0, 0, 0), [0.0] * 4))  # fmt: skip
    with LogWriter(gs) as w:
        if with_clock:
            w.clock_origin(base + late_s)
        for k in range(200):
            t = k / 20  # station clock; the emulator's clock reads t + late_s then
            z = 0.1 * (t + late_s)
            w.write("/quad1/mocap/pose", round(t * 1e9),
                    pose_in_frame(round(t * 1e9), (0.0, 0.0, z), 0, 0, 0))  # fmt: skip
    return [emu, gs]


@pytest.mark.parametrize("with_clock", [True, False])
def test_replay_merges_the_logs_on_the_first_logs_clock(
    tmp_path: pathlib.Path, with_clock: bool
) -> None:
    late = 0.48
    tl = Timeline.from_files(_pair(tmp_path, late, with_clock))
    truth = [m for m in tl.messages if m.topic == "/quad1/truth/state"]
    pose = [m for m in tl.messages if m.topic == "/quad1/mocap/pose"]
    # the station's log moved onto the emulator's (the first) clock: +0.48 s
    shift = late if with_clock else 0.0
    assert pose[0].log_time_ns / 1e9 == pytest.approx(shift, abs=1e-9)
    assert truth[0].log_time_ns == 0
    # at any merged instant the station saw what the truth was then
    for m in pose[::25]:
        t = m.log_time_ns / 1e9
        z_truth = 0.1 * t
        z_seen = m.data["pose"]["position"]["z"]
        if with_clock:
            assert z_seen == pytest.approx(z_truth, abs=1e-9)
        else:  # unaligned: off by the clocks' difference
            assert z_seen - z_truth == pytest.approx(0.1 * late, abs=1e-9)
