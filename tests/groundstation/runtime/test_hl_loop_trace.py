"""LoopTrace: late ticks are blamed on the first cause that fits (times are arguments)."""

from __future__ import annotations

import gc

from groundstation.runtime.loop import LoopTrace


def period(
    tr: LoopTrace,
    due: float,
    start: float,
    *,
    wait_from: float | None = None,
    wait: tuple[float, float, float, bool] | None = None,
    input_end: float | None = None,
    spin_from: float | None = None,
) -> str | None:
    if wait_from is not None:
        tr.waiting(wait_from)
    if wait is not None:
        tr.waited(*wait)
    if input_end is not None:
        tr.handled_input(input_end)
    if spin_from is not None:
        tr.spinning(spin_from)
    cause = tr.tick(due, start)
    tr.done(start + 0.001)
    return cause


def test_on_time_ticks_are_not_late() -> None:
    tr = LoopTrace(late_s=0.001)
    assert period(tr, 1.0, 1.0002, wait_from=0.96, wait=(0.96, 0.0395, 0.9996, False)) is None
    s = tr.summary()
    assert s["ticks"] == 1 and s["late"] == 0 and s["late_why"] == ""
    assert s["work_p50_s"] is not None and abs(s["work_p50_s"] - 0.001) < 1e-9


def test_each_cause() -> None:
    tr = LoopTrace(late_s=0.001)
    # began waiting only after the tick was due: the previous tick's work ran over
    assert period(tr, 1.0, 1.004, wait_from=1.003) == "work"
    # the sleep asked to end at 1.9985 and ended at 2.005, 6.5 ms late: a late wake-up
    assert period(tr, 2.0, 2.005, wait_from=1.96, wait=(1.96, 0.0385, 2.005, False)) == "wakeup"
    # woken by input in time, handling it ran past the due time
    assert (
        period(tr, 3.0, 3.003, wait_from=2.96, wait=(2.96, 0.03, 2.99, True), input_end=3.0025)
        == "input"
    )
    # reached the spin in time and still started late: preempted while spinning
    assert (
        period(tr, 4.0, 4.003, wait_from=3.96, wait=(3.96, 0.0395, 3.9996, False), spin_from=3.9996)
        == "spin"
    )
    s = tr.summary()
    assert s["late"] == 4 and s["late_causes"] == {"work": 1, "wakeup": 1, "input": 1, "spin": 1}
    assert s["late_why"] == "work 1, wakeup 1, input 1, spin 1"
    assert s["wake_late_max_s"] is not None and abs(s["wake_late_max_s"] - 0.0065) < 1e-9


def test_a_collection_before_a_late_tick_is_blamed() -> None:
    tr = LoopTrace(late_s=0.001)
    tr._on_gc("start", {"generation": 2})
    tr._gc_t0 = 0.0  # pretend it started long ago: it took well over the lateness
    tr._on_gc("stop", {"generation": 2})
    assert period(tr, 1e9, 1e9 + 0.002, wait_from=1e9 - 0.04) == "gc"
    assert tr.summary()["gc_collections"] == {2: 1}


def test_gc_hook_installs_and_removes() -> None:
    tr = LoopTrace()
    tr.install_gc_hook()
    try:
        gc.collect()
    finally:
        tr.remove_gc_hook()
    assert tr.gc_by_gen[2] >= 1 and tr._on_gc not in gc.callbacks


def test_the_input_guard_follows_the_longest_recent_handling() -> None:
    tr = LoopTrace()
    assert tr.input_guard(0.002, 0.015) == 0.002  # nothing handled yet: the floor
    tr.waited(0.0, 0.01, 0.005, True)
    tr.handled_input(0.009)  # took 4 ms
    assert abs(tr.input_guard(0.002, 0.015) - 0.006) < 1e-12
    assert tr.input_guard(0.002, 0.004) == 0.004  # capped
    assert tr.summary()["input_max_s"] is not None
