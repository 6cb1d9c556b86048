"""The loop's pacing aids: its thread's scheduling class (`apply_scheduling`), and where its
late ticks come from (`LoopTrace`), measured by the loop itself (every time is an argument; the
shell passes `time.monotonic()` readings; the garbage collector hook reads the clock itself).

A tick is *late* when it starts more than `late_s` after it was due. Each late tick is blamed
on one cause, the first that fits:

    work    the loop only began waiting after the tick was already due (the previous tick's
            own work, or a stall, ran into this one)
    gc      a garbage collection ran between the previous tick's end and this tick's start
    wakeup  the last blocking wait returned more than `late_s` after its timeout: the thread
            was runnable but not running (CPU taken by other processes) or was waiting for
            the GIL (another thread of this process held it)
    input   handling input that arrived during the wait ran past the due time
    spin    the loop reached its final busy-wait in time and still started late (preempted
            while spinning)

The wake-up latency of every wait that timed out (returned minus asked) and the tick's work
time are kept as samples, as are the garbage collections' durations (`gc.callbacks`).
"""

from __future__ import annotations

import gc
import os
import time
from collections import Counter, deque
from typing import Any

from groundstation.runtime.stats import Ring

CAUSES = ("work", "gc", "wakeup", "input", "spin")


RT_PRIORITY = 20  # SCHED_FIFO priority of the runtime's loop thread (1…99)
EMULATOR_RT_PRIORITY = 10  # `firmware-emu serve`'s loop (and its log writer): below the runtime


def apply_scheduling(policy: str, priority: int = RT_PRIORITY) -> str:
    """Raise the calling thread's scheduling class as far as `policy` and privileges allow;
    returns what was obtained ("fifo N", "nice N" or "normal"). Threads started afterwards
    inherit it."""
    if policy not in ("normal", "nice", "fifo"):
        raise ValueError(f"scheduling must be normal, nice or fifo; got {policy!r}")
    if policy == "fifo" and hasattr(os, "sched_setscheduler"):
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            return f"fifo {priority}"
        except (PermissionError, OSError):
            pass
    if policy in ("fifo", "nice"):
        try:
            os.setpriority(os.PRIO_PROCESS, 0, -10)
            return "nice -10"
        except (PermissionError, OSError):
            pass
    return "normal"


class LoopTrace:
    """Per-tick bookkeeping of a paced loop: call `waiting`, `waited`, `spinning`, `tick`,
    `done` in that order each period (the middle three as often as they happen)."""

    def __init__(self, late_s: float = 0.001, window: int = 100_000) -> None:
        self.late_s = late_s
        self.ticks = 0
        self.late = 0
        self.causes: Counter[str] = Counter()
        # the newest `window` samples each (fixed memory: a run of hours must not grow)
        self.wake_late = Ring(window)  # timed-out waits: returned − asked
        self.work = Ring(window)  # tick start → tick done
        self.input_s = Ring(window)  # wait returned → its input handled
        self.recent_input: deque[float] = deque(maxlen=64)
        self.gc_s = Ring(window)  # each collection's duration
        self.gc_by_gen: Counter[int] = Counter()
        self._gc_t0: float | None = None
        self._gc_since = 0.0  # collection time since the last tick
        self._enabled = False
        self._reset_period()

    def _reset_period(self) -> None:
        self._wait_from: float | None = None
        self._last_return: float | None = None
        self._last_overslept = 0.0
        self._input_end: float | None = None
        self._spin_from: float | None = None
        self._tick_t: float | None = None

    # ------------------------------------------------------------- garbage collector hook
    def install_gc_hook(self) -> None:
        if not self._enabled:
            self._enabled = True
            gc.callbacks.append(self._on_gc)

    def remove_gc_hook(self) -> None:
        if self._enabled:
            self._enabled = False
            gc.callbacks.remove(self._on_gc)

    def _on_gc(self, phase: str, info: dict[str, Any]) -> None:
        now = time.monotonic()  # the only clock read here: the collector has no other hook
        if phase == "start":
            self._gc_t0 = now
        elif self._gc_t0 is not None:
            d = now - self._gc_t0
            self._gc_t0 = None
            self.gc_s.add(d)
            self._gc_since += d
            self.gc_by_gen[int(info.get("generation", -1))] += 1

    # ------------------------------------------------------------- the period
    def waiting(self, now: float) -> None:
        """The loop starts waiting for the next tick."""
        if self._wait_from is None:
            self._wait_from = now

    def waited(self, called: float, timeout: float, returned: float, ready: bool) -> None:
        """One blocking wait (select) asked for `timeout` s; `ready`: input woke it."""
        self._last_return = returned
        overslept = returned - called - timeout
        self._last_overslept = 0.0 if ready else overslept
        if not ready and timeout > 0.0:
            self.wake_late.add(overslept)

    def handled_input(self, now: float) -> None:
        self._input_end = now
        if self._last_return is not None:
            d = now - self._last_return
            self.input_s.add(d)
            self.recent_input.append(d)

    def input_guard(self, floor_s: float, cap_s: float) -> float:
        """How long before a tick to stop handling input: 1.5 × the longest of the recent
        handlings, within [floor_s, cap_s]."""
        longest = max(self.recent_input, default=0.0)
        return min(max(floor_s, 1.5 * longest), cap_s)

    def spinning(self, now: float) -> None:
        """The final busy-wait begins."""
        if self._spin_from is None:
            self._spin_from = now

    def tick(self, due: float, start: float) -> str | None:
        """The tick due at `due` starts at `start`; its cause if it is late, else None."""
        self.ticks += 1
        self._tick_t = start
        gc_since, self._gc_since = self._gc_since, 0.0
        if start - due <= self.late_s:
            return None
        self.late += 1
        if self._wait_from is None or self._wait_from >= due:
            cause = "work"
        elif gc_since > 0.5 * (start - due):
            cause = "gc"
        elif (
            self._last_return is not None
            and self._last_return > due - self.late_s
            and self._last_overslept > self.late_s
        ):
            cause = "wakeup"
        elif self._input_end is not None and self._input_end > due:
            cause = "input"
        else:
            cause = "spin"
        self.causes[cause] += 1
        return cause

    def done(self, now: float) -> None:
        """The tick's work is done."""
        if self._tick_t is not None:
            self.work.add(now - self._tick_t)
        self._reset_period()

    # ------------------------------------------------------------- results
    def late_why(self) -> str:
        if not self.late:
            return ""
        return ", ".join(f"{c} {self.causes[c]}" for c in CAUSES if self.causes[c])

    def summary(self) -> dict[str, Any]:
        """Plain numbers (picklable) for `RunSummary.trace`."""
        return {
            "ticks": self.ticks,
            "late": self.late,
            "late_share": self.late / self.ticks if self.ticks else 0.0,
            "late_why": self.late_why(),
            "late_causes": dict(self.causes),
            "wake_late_p50_s": self.wake_late.percentile(50),
            "wake_late_p99_s": self.wake_late.percentile(99),
            "wake_late_max_s": self.wake_late.max(),
            "work_p50_s": self.work.percentile(50),
            "work_p99_s": self.work.percentile(99),
            "work_max_s": self.work.max(),
            "input_p99_s": self.input_s.percentile(99),
            "input_max_s": self.input_s.max(),
            "gc_collections": dict(self.gc_by_gen),
            "gc_max_s": self.gc_s.max(),
        }
