"""Parallel efficiency of a sweep on the local Dask cluster against the same runs in series.

    nice -n 10 .venv/bin/python benchmarks/sweep_efficiency.py [--runs 20] [--workers 2]

The runs: `hover` at its defaults (40 s calibration, 28 s flight, ~70 s simulated) over seeds
0..N-1, each `sweep.run.execute` exactly as a sweep does it (no MCAP log). In one benchmark run:

* series: the N runs one after another in this process, after one warm-up run (imports, numba's
  cached kernels), the first half before the parallel phase and the second after it (so a load
  that drifts during the benchmark weighs on both sides alike);
* parallel: a `LocalCluster` (a worker process per core, one thread each): its start and every
  worker's warm-up (the same imports and one short run, `client.run`) are timed apart, then the
  same N runs through `SweepExecutor.rows`.

efficiency = T_series / (workers × T_parallel) for the runs themselves ("warm"), and with the
cluster's start and warm-up added to T_parallel ("end to end"). It splits into the workers' busy
fraction (Dask's own overhead) and the runs' slowdown on the workers against in series (the
machine's contention for cores); the same runs on a plain `ProcessPoolExecutor` (no Dask) show
what the machine itself allows. The load average is printed with each phase: on a shared
machine other work takes cores from both sides, and more from the parallel side.
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor


def _warm() -> float:
    t0 = time.perf_counter()
    from firmware_emu.sweep.plan import make_task
    from firmware_emu.sweep.run import execute

    row = execute(make_task("hover", {"calibration_s": 0.5, "duration_s": 0.5}, 0))
    assert row["status"] == "ok", row.get("traceback")
    return time.perf_counter() - t0


def _nothing(_: int) -> None:
    time.sleep(0.2)  # long enough that every pool process takes one


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    a = ap.parse_args()
    from firmware_emu.sweep.executor import SweepExecutor
    from firmware_emu.sweep.plan import make_task
    from firmware_emu.sweep.run import execute

    tasks = [make_task("hover", {}, s, "efficiency") for s in range(a.runs)]
    print(f"{a.runs} hover runs, {a.workers} workers, {os.cpu_count()} cores; {_load()}")

    _warm()
    half = len(tasks) // 2
    t0 = time.perf_counter()
    serial = [execute(t) for t in tasks[:half]]
    t_series = time.perf_counter() - t0
    print(f"series, first half:  {t_series:7.2f} s; {_load()}")

    t0 = time.perf_counter()
    with SweepExecutor(workers=a.workers) as ex:
        ex.wait_for_workers(a.workers)
        t_start = time.perf_counter() - t0
        t1 = time.perf_counter()
        ex.client.run(_warm)
        t_warm = time.perf_counter() - t1
        t1 = time.perf_counter()
        rows = [row for _, row in ex.rows(tasks)]
        t_par = time.perf_counter() - t1
    assert len(rows) == len(tasks) and all(r["status"] == "ok" for r in rows)
    per_p = sum(r["wall_s"] for r in rows) / len(rows)
    workers = len({r["worker"] for r in rows})
    print(f"cluster:  {t_start:7.2f} s to start, {t_warm:.2f} s to warm every worker")
    print(f"parallel: {t_par:7.2f} s ({per_p:.2f} s per run on {workers} workers); {_load()}")

    # the same runs on a plain process pool (no Dask): what the machine itself allows
    with ProcessPoolExecutor(max_workers=a.workers, initializer=_warm) as pool:
        list(pool.map(_nothing, range(a.workers)))  # every process started and warm
        t1 = time.perf_counter()
        pooled = list(pool.map(execute, tasks))
        t_pool = time.perf_counter() - t1
    assert all(r["status"] == "ok" for r in pooled)
    print(f"pool:     {t_pool:7.2f} s (concurrent.futures, no Dask); {_load()}")

    t0 = time.perf_counter()
    serial += [execute(t) for t in tasks[half:]]
    t_series += time.perf_counter() - t0
    assert all(r["status"] == "ok" for r in serial)
    per_s = sum(r["wall_s"] for r in serial) / len(serial)
    print(f"series:   {t_series:7.2f} s ({per_s:.2f} s per run, halves before and after the "
          f"parallel phase); {_load()}")  # fmt: skip
    same = [r["m.quad1.rms_error_m"] for r in serial] == [
        {x["seed"]: x for x in rows}[s]["m.quad1.rms_error_m"] for s in range(a.runs)
    ]
    print(f"same results in series and in parallel: {same}")
    e_warm = t_series / (a.workers * t_par)
    e_all = t_series / (a.workers * (t_start + t_warm + t_par))
    print(f"efficiency: {100 * e_warm:.1f} % (runs), {100 * e_all:.1f} % (end to end, with the "
          "cluster's start and warm-up)")  # fmt: skip
    # efficiency = busy × per_s / per_p: Dask's own overhead, then the machine's contention
    busy = sum(r["wall_s"] for r in rows) / (a.workers * t_par)
    print(
        f"  workers busy {100 * busy:.1f} % of the parallel phase (Dask's overhead); a run "
        f"took {per_p / per_s:.2f}x as long on a worker as in series (contention for cores)"
    )
    e_pool = t_series / (a.workers * t_pool)
    print(f"  a plain process pool on the same runs: {100 * e_pool:.1f} %; Dask / pool "
          f"{100 * t_pool / t_par:.1f} %")  # fmt: skip


if __name__ == "__main__":
    main()
