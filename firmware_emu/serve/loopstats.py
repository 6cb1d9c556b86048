"""The serve loop's timing record and its report, in memory that does not grow with the run.

Every tick is counted (late ticks, work over budget, the largest period error); the percentiles
come from the newest `WINDOW_TICKS` ticks, kept in fixed numpy rings
(`groundstation.runtime.stats.Ring`). Until this module, serve kept three Python lists of
floats, an entry each a tick: 629 allocated blocks a second, ~72 MB an hour of the emulator's
memory, the larger part of the growth the soak benchmark measured.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from groundstation.runtime.stats import Ring

LATE_S = 0.001  # a period off by more than this is a late tick in the report
WINDOW_TICKS = 200 * 600  # percentiles over the newest 10 minutes at 200 Hz (2.9 MB)


class LoopStats:
    """Per tick: its work (start to sleep) and CPU time, then the start of the next tick.

    Tick i runs from its start to the next one's; the first tick's start is the loop's clock
    origin, which is not recorded, so its period is not counted (as `loop_report` has it). A
    period longer than dt + `LATE_S` is "work over budget" when the tick's work alone overran
    dt, otherwise "woke late": the work fitted and the sleep ended late (the scheduler ran
    something else, or another thread held the GIL)."""

    def __init__(self, dt: float, window: int = WINDOW_TICKS) -> None:
        self.dt = dt
        self.periods = 0  # ticks with a period (all but the first)
        self.late = 0
        self.over_budget = 0
        self.err_max_s = 0.0
        self._err = Ring(window)  # |period - dt| [s]
        self._busy = Ring(window)  # [s]
        self._cpu = Ring(window)  # [s]
        self._start: float | None = None

    def tick(self, busy_s: float, cpu_s: float | None, next_start: float) -> None:
        """This tick worked ``busy_s`` (``cpu_s`` of its thread's CPU time, or None if not
        measured); the next one starts at ``next_start`` (monotonic [s])."""
        self._busy.add(busy_s)
        if cpu_s is not None:
            self._cpu.add(cpu_s)
        if self._start is not None:
            period = next_start - self._start
            err = abs(period - self.dt)
            self.periods += 1
            self._err.add(err)
            self.err_max_s = max(self.err_max_s, err)
            if period > self.dt + LATE_S:
                self.late += 1
                if busy_s > self.dt - 1e-4:
                    self.over_budget += 1
        self._start = next_start

    def report(self, resyncs: int) -> str:
        """The period error (p50, p99, max) and why the late ticks were late."""
        err = self._err.values() * 1e3
        newest = "" if self.periods <= self._err.capacity else f" (p50/p99: newest {len(err)})"
        msg = (
            f"loop period error p50 {np.percentile(err, 50):.3f} ms, "
            f"p99 {np.percentile(err, 99):.3f} ms, max {self.err_max_s * 1e3:.3f} ms over "
            f"{self.periods} ticks{newest}, {resyncs} resyncs; {self.late} late > "
            f"{LATE_S * 1e3:g} ms ({self.over_budget} work over budget, "
            f"{self.late - self.over_budget} woke late); "
            f"tick work p99 {np.percentile(self._busy.values() * 1e3, 99):.3f} ms"
        )
        if self._cpu.count:
            c = self._cpu.values() * 1e3
            msg += f", tick CPU p99 {np.percentile(c, 99):.3f} max {c.max():.3f} ms"
        return msg


def loop_report(
    periods: Sequence[float],
    busy: Sequence[float],
    dt: float,
    resyncs: int,
    cpu: Sequence[float] | None = None,
) -> str:
    """`LoopStats.report` of a recorded run: tick i works ``busy[i]`` (``cpu[i]`` of CPU) and
    the next tick starts at ``periods[i]``."""
    s = LoopStats(dt, window=max(1, len(periods)))
    for i, start in enumerate(periods):
        s.tick(busy[i], cpu[i] if cpu else None, start)
    return s.report(resyncs)
