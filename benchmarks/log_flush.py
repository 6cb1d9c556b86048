"""What flushing the log more often costs: a chunk every 1 s (the library's default) against
every 0.15 s (`REALTIME_FLUSH_INTERVAL_S`, the real-time shells': a SIGKILL then costs
≤ 0.25 s of log, tests/system/test_sigkill_logs.py).

Lockstep, in this process: `hover` with the full MCAP log (fw/trace on) and each interval on
the wall clock, interleaved, best of ``--repeat``; in-loop × real time, chunks and file size.
A lockstep run is not real time, so its own default stays 1 s; this shows what the shorter
interval would cost it. The serve loop's side is `benchmarks/serve_loop.py --emu` against a
build with the old interval (its period p99 and CPU).

    .venv/bin/python benchmarks/log_flush.py [--repeat 3] [--flight-s 60]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from mcap.reader import make_reader

from firmware_emu.scenarios import get_scenario
from firmware_emu.sim.log import SimLog
from firmware_emu.sim.runner import SimConfig, run_scenario
from groundstation.mcaplog.writer import DEFAULT_FLUSH_INTERVAL_S, REALTIME_FLUSH_INTERVAL_S


def _chunks(path: Path) -> int:
    with path.open("rb") as f:
        s = make_reader(f).get_summary()
    return 0 if s is None else len(s.chunk_indexes)


def lockstep(flush_s: float, flight_s: float, out: Path) -> tuple[float, int, int]:
    """(in-loop × real time, chunks, bytes) of hover seed 3 with a chunk every ``flush_s``."""
    log = SimLog(out, flush_interval_s=flush_s)
    t0 = time.perf_counter()
    run = run_scenario(get_scenario("hover"), SimConfig(seed=3, flight_s=flight_s), log=log)
    log.close()
    wall = time.perf_counter() - t0
    return run.sim_seconds / wall, _chunks(out), out.stat().st_size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--flight-s", type=float, default=60.0)
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")
    run_scenario(get_scenario("hover"), SimConfig(seed=3, flight_s=1.0))  # warm (numba)
    intervals = (DEFAULT_FLUSH_INTERVAL_S, REALTIME_FLUSH_INTERVAL_S)
    best: dict[float, tuple[float, int, int]] = {}
    with tempfile.TemporaryDirectory() as d:
        for i in range(a.repeat):
            for s in intervals:  # interleaved: both see the same machine
                r = lockstep(s, a.flight_s, Path(d) / f"h{i}-{s}.mcap")
                if s not in best or r[0] > best[s][0]:
                    best[s] = r
    print(f"{'flush every':>12}  {'x real time':>11}  {'chunks':>6}  {'MB':>6}")
    for s in intervals:
        x, n, size = best[s]
        print(f"{s:>10.2f} s  {x:>11.1f}  {n:>6}  {size / 1e6:>6.2f}")
    slow, fast = best[intervals[0]][0], best[intervals[1]][0]
    print(f"cost of {intervals[1]} s: speed x{fast / slow:.3f}, size "
          f"x{best[intervals[1]][2] / best[intervals[0]][2]:.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
