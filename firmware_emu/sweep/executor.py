"""The shell that runs a sweep on Dask distributed and records every row as it arrives.

`SweepExecutor` is a Dask client: on a `LocalCluster` of one worker process per core (one
thread each: a lockstep run is one busy Python thread, and the GIL would serialise threads) or,
with ``scheduler="tcp://HOST:8786"``, on an existing cluster whose workers have nothing but
quadlink installed (the task is a `plan.RunTask`, the function `run.execute`: both importable
from quadlink). `run_sweep` skips the runs the table already has, submits the rest, appends each
row the moment its run ends (a run that raised is an error row; a worker lost under a run is
one too), and shows runs done/total, failures and ETA (tqdm).
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from firmware_emu.sweep.plan import RunTask
from firmware_emu.sweep.run import error_row, execute
from firmware_emu.sweep.table import ResultTable


class SweepExecutor:
    """A Dask client and, without ``scheduler``, the local cluster it owns (closed on exit)."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None) -> None:
        from dask.distributed import Client, LocalCluster

        self._cluster = None
        if scheduler is None:
            self._cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",  # no fixed port to collide on
                silence_logs=logging.WARNING,
            )
            self.client = Client(self._cluster)
        else:
            self.client = Client(scheduler, timeout="30s")
        self.address = self.client.scheduler.address

    @property
    def n_workers(self) -> int:
        return max(1, len(self.client.nthreads()))

    def wait_for_workers(self, n: int, timeout_s: float = 60.0) -> None:
        self.client.wait_for_workers(n, timeout=timeout_s)

    def rows(self, tasks: Sequence[RunTask]) -> Iterator[tuple[RunTask, dict[str, Any]]]:
        """Run ``tasks``; yield (task, row) as each run ends, in the order they end."""
        from dask.distributed import as_completed

        if not tasks:
            return
        futures = self.client.map(execute, list(tasks), key=[f"run-{t.key}" for t in tasks],
                                  pure=False)  # fmt: skip
        by_key = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        for fut in as_completed(futures):
            task = by_key[fut.key]
            try:
                row = fut.result()
            except Exception as e:
                row = error_row(task, e)
            fut.release()
            yield task, row

    def close(self) -> None:
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self) -> SweepExecutor:
        return self

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


@dataclass(frozen=True)
class SweepSummary:
    total: int  # runs in the plan
    skipped: int  # already in the table
    ran: int
    errors: int  # of those that ran
    failed: int  # ran, no error, criteria failed


def todo(tasks: Sequence[RunTask], table: ResultTable, retry_errors: bool = False) -> list[RunTask]:
    """The tasks without a row (``retry_errors``: also those whose row is an error)."""
    have = table.keys(errors=not retry_errors)
    return [t for t in tasks if t.key not in have]


def run_sweep(
    tasks: Sequence[RunTask],
    table: ResultTable,
    executor: SweepExecutor,
    retry_errors: bool = False,
    progress: bool = True,
    on_row: Callable[[RunTask, dict[str, Any]], None] | None = None,
) -> SweepSummary:
    """Run what ``table`` lacks of ``tasks`` on ``executor``, appending each row to ``table``."""
    work = todo(tasks, table, retry_errors)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(tasks), initial=len(tasks) - len(work), unit="run",
                   desc="sweep", file=sys.stderr, dynamic_ncols=True)  # fmt: skip
    errors = failed = 0
    try:
        for task, row in executor.rows(work):
            table.append(row)
            if row["status"] == "error":
                errors += 1
            elif not row.get("passed"):
                failed += 1
            if on_row is not None:
                on_row(task, row)
            if bar is not None:
                bar.set_postfix(errors=errors, failed=failed, refresh=False)
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return SweepSummary(len(tasks), len(tasks) - len(work), len(work), errors, failed)
