"""The serve loop's log never ends an MCAP chunk inside a tick: only `ServeLog.tick_done`, at
the end of a tick with slack left, does (the ~1 s flush was the loop's late tick); and the
loop's report says why late ticks were late."""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest
from mcap.reader import make_reader

from firmware_emu.serve.log import FLUSH_DEFER_MAX_S, FLUSH_SLACK_S, ServeLog
from firmware_emu.serve.loopstats import LoopStats, loop_report
from groundstation.mcaplog.bgfile import BackgroundFile
from groundstation.mcaplog.reader import read_messages
from groundstation.mcaplog.writer import REALTIME_FLUSH_INTERVAL_S as EVERY_S

DT = 0.005


def _tick(log: ServeLog, k: int) -> None:
    """What one loop tick writes: the firmware boundary and a raw serial record."""
    t = k * DT
    log.fw_trace(t, "quad1", b"\x01\x02", b"", None, (1000.0, 1000.0, 1000.0, 1000.0))
    log.raw(t, "quad1", "tx", b"\xaa" * 20)


def _chunks(path: Path) -> int:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return len(summary.chunk_indexes)


def test_writes_never_end_a_chunk_only_tick_done_does(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    log = ServeLog(path)
    assert isinstance(log.writer._file, BackgroundFile)  # disk writes off the loop thread
    wall = 1000.0
    assert log.tick_done(wall, slack_s=0.004)  # the first tick starts the timer
    n0 = log.writer.flush_count
    for k in range(2000):  # 10 s of ticks (> 256 kB, the default chunk size), no tick_done
        _tick(log, k)
    assert log.writer.flush_count == n0
    ended = []
    for k in range(2000, 2100):  # 0.5 s of ticks, each ending with plenty of slack
        _tick(log, k)
        wall += DT
        if log.tick_done(wall, slack_s=0.004):
            ended.append(k)
    # every flush interval (0.15 s: a crash costs <= 0.25 s of log), at a tick's end
    assert len(ended) == 3 and all(
        abs(b - a - EVERY_S / DT) <= 1 for a, b in itertools.pairwise(ended)
    )
    log.close()
    assert _chunks(path) == 4  # the three flushes' and the last: no write ended one
    assert len(list(read_messages(path, ["/quad1/fw/trace"]))) == 2100


def test_a_tick_without_slack_defers_the_flush_but_not_forever(tmp_path: Path) -> None:
    log = ServeLog(tmp_path / "b.mcap")
    wall = 50.0
    assert log.tick_done(wall, slack_s=1.0)
    tight = FLUSH_SLACK_S / 2
    flushed_at = None
    for k in range(1, 400):  # every tick runs late-ish: too little slack to flush in
        _tick(log, k)
        if log.tick_done(wall + k * DT, slack_s=tight):
            flushed_at = k * DT
            break
    assert flushed_at is not None
    # deferred, then forced when overdue
    assert EVERY_S + FLUSH_DEFER_MAX_S - 1e-9 <= flushed_at <= EVERY_S + FLUSH_DEFER_MAX_S + DT
    # with slack again, the next one comes at the normal interval
    nxt = next(
        k * DT for k in range(1, 400) if log.tick_done(wall + flushed_at + k * DT, slack_s=0.004)
    )
    assert abs(nxt - EVERY_S) < 2 * DT
    log.close()


def test_clean_stop_loses_nothing(tmp_path: Path) -> None:
    log = ServeLog(tmp_path / "c.mcap")
    for k in range(777):
        _tick(log, k)
        log.tick_done(k * DT, slack_s=0.004)
    log.event(777 * DT, "stopping")
    log.close()
    msgs = list(read_messages(tmp_path / "c.mcap"))
    assert sum(m.topic == "/quad1/fw/trace" for m in msgs) == 777
    assert sum(m.topic == "/quad1/serial/tx" for m in msgs) == 777
    assert msgs[-1].topic == "/events"


def test_loop_report_tells_work_overruns_from_late_wakeups() -> None:
    # tick i runs from starts[i - 1] to starts[i] and works busy[i] of it (busy[0]: the first)
    starts = [i * DT for i in range(1, 11)]
    busy = [0.001] * 10
    starts[4:] = [s + 0.003 for s in starts[4:]]  # tick 4 took 8 ms: it worked 8 ms
    busy[4] = 0.008
    starts[8:] = [s + 0.002 for s in starts[8:]]  # tick 8 took 7 ms but worked 1: woke late
    msg = loop_report(starts, busy, DT, 0)
    assert "2 late > 1 ms (1 work over budget, 1 woke late)" in msg
    assert "max 3.000 ms" in msg and "0 resyncs" in msg


def test_loop_stats_count_every_tick_in_memory_that_does_not_grow() -> None:
    """An hour-long serve must not grow with its ticks: counts and the max cover every tick,
    percentiles the newest `window`; the ring buffers stay their size."""
    s = LoopStats(DT, window=1000)
    t = 0.0
    for i in range(5000):
        late = i == 10  # one 4 ms late tick, long before the newest 1000
        t += DT + (0.004 if late else 0.0)
        s.tick(0.001, 0.0005, t)
    assert s.periods == 4999 and s.late == 1 and s.over_budget == 0
    assert s.err_max_s == pytest.approx(0.004)
    assert len(s._err) == 1000 and s._err.capacity == 1000 and s._err.count == 4999
    msg = s.report(0)
    assert "max 4.000 ms over 4999 ticks (p50/p99: newest 1000)" in msg
    assert "1 late > 1 ms (0 work over budget, 1 woke late)" in msg
    assert "p99 0.000 ms" in msg  # the newest 1000 were all on time
