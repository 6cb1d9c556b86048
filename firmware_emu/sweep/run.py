"""One run of a sweep, as a worker does it: the task in, its table row out, never an exception.

A run that raises (a value the scenario cannot take, a bug) becomes an error row with the
exception and its traceback, so the sweep goes on. With ``task.log_dir`` the run's MCAP log is
written there and its path goes into the row.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from pathlib import Path
from typing import Any

from firmware_emu.sweep.plan import RunTask


def base_row(task: RunTask) -> dict[str, Any]:
    row: dict[str, Any] = {
        "key": task.key,
        "scenario": task.scenario,
        "seed": task.seed,
        "block": task.block,
    }
    row.update({f"p.{k}": v for k, v in task.params.items()})
    return row


def error_row(task: RunTask, exc: BaseException, wall_s: float = float("nan")) -> dict[str, Any]:
    """The row of a run that raised ``exc`` (on the worker, or a worker lost under it)."""
    row = base_row(task)
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    row.update(status="error", wall_s=wall_s, error=f"{type(exc).__name__}: {exc}", traceback=tb)
    return row


def execute(task: RunTask) -> dict[str, Any]:
    """Fly ``task`` and return its row (status ok, criteria, metrics) or its error row.

    One BLAS thread per run (threadpoolctl): a run is one core's work, and OpenBLAS's own
    thread pool, one thread per core in every worker, made two workers on two cores run each
    run 2.7x slower (parallel efficiency 37 %; 88-91 % with one thread, measured by
    benchmarks/sweep_efficiency.py on an idle machine)."""
    from threadpoolctl import threadpool_limits

    t0 = time.perf_counter()
    try:
        with threadpool_limits(limits=1):
            return _fly(task, t0)
    except Exception as e:
        return error_row(task, e, time.perf_counter() - t0)


def _fly(task: RunTask, t0: float) -> dict[str, Any]:
    from firmware_emu.sim.runner import run_scenario
    from firmware_emu.sweep.variant import build_run

    spec, cfg = build_run(task.scenario, task.params, task.seed)
    log = None
    path = None
    if task.log_dir is not None:
        from firmware_emu.sim.log import SimLog

        path = Path(task.log_dir) / f"{task.scenario}-seed{task.seed}-{task.key}.mcap"
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {"scenario": spec.name, "seed": str(task.seed), "sweep_key": task.key}
        log = SimLog(path, metadata=meta)
    try:
        run = run_scenario(spec, cfg, log=log)
    finally:
        if log is not None:
            log.close()
    r = run.result
    row = base_row(task)
    row.update(
        status="ok",
        passed=r.passed,
        reproduced=bool(spec.expect.reproduced(r)),
        wall_s=time.perf_counter() - t0,
        sim_s=run.sim_seconds,
        log="" if path is None else str(path),
        worker=f"{socket.gethostname()}:{os.getpid()}",
    )
    for c in r.criteria:
        row[f"c.{c.name}"] = float(c.value)
        row[f"c.{c.name}.ok"] = bool(c.ok)
    row.update({f"m.{k}": float(v) for k, v in r.metrics.items()})
    return row
