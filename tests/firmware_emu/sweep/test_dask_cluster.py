"""A sweep through `--scheduler` on a real Dask cluster: a `dask scheduler` and two `dask worker`
processes on localhost (ephemeral ports), the sweep command as a process of its own.

Every row is there (the ok runs and the injected failing run's error rows with their
tracebacks), the runs ran in the cluster's worker processes, and a resumed sweep redoes
nothing. Each phase waits on its own condition with its own bound; the processes are ended in
every case.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from firmware_emu.sweep.plan import plan
from firmware_emu.sweep.spec import parse_spec
from firmware_emu.sweep.table import ResultTable

DASK = Path(sys.executable).parent / "dask"
SPEC = """\
name = "dask-smoke"
scenario = "hover"
seeds = 2
[fixed]
calibration_s = 1.0
duration_s = 2.0
[[grid]]
kp = [1.5, 2.5]
[[grid]]
label = "injected failure"   # off the 10–100 Hz range: the run raises SimSetupError
hl_rate_hz = [7.0]
"""


def _wait(
    cond: Callable[[], bool], timeout_s: float, what: str, procs: list[subprocess.Popen]
) -> None:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if cond():
            return
        for p in procs:
            assert p.poll() is None, f"{p.args[:2]} exited with {p.returncode} while {what}"
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout_s} s {what}")


def _address(sched_file: Path) -> str | None:
    """The scheduler's address once its file is written whole."""
    try:
        return str(json.loads(sched_file.read_text())["address"])
    except (OSError, ValueError, KeyError):
        return None


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=5)


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[tuple[str, set[int]]]:
    if not DASK.exists():
        pytest.skip(f"no dask command beside {sys.executable}")
    sched_file = tmp_path / "scheduler.json"
    common = {"cwd": tmp_path, "start_new_session": True, "stdout": subprocess.DEVNULL}
    procs: list[subprocess.Popen] = []
    logs = []
    try:
        log = (tmp_path / "scheduler.log").open("w")
        logs.append(log)
        procs.append(subprocess.Popen(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(sched_file)], stderr=log, **common,
        ))  # fmt: skip
        _wait(lambda: _address(sched_file) is not None, 60, "waiting for the scheduler file",
              procs)  # fmt: skip
        address = _address(sched_file)
        assert address is not None
        for i in range(2):
            log = (tmp_path / f"worker{i}.log").open("w")
            logs.append(log)
            procs.append(subprocess.Popen(
                [str(DASK), "worker", address, "--nworkers", "1", "--nthreads", "1",
                 "--no-dashboard", "--name", f"w{i}", "--host", "127.0.0.1"],
                stderr=log, **common,
            ))  # fmt: skip
        from dask.distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=90)
            pids = set(c.run(os.getpid).values())
        yield address, pids
    finally:
        _stop(procs)
        for log in logs:
            log.close()


@pytest.mark.slow
def test_a_sweep_on_a_cluster_has_every_row_resumes_and_records_the_failure(
    cluster: tuple[str, set[int]], tmp_path: Path
) -> None:
    address, worker_pids = cluster
    spec = tmp_path / "smoke.toml"
    spec.write_text(SPEC)
    table = tmp_path / "out" / "smoke.csv"
    argv = [sys.executable, "-m", "firmware_emu", "sweep", str(spec), "--out", str(table),
            "--scheduler", address, "--quiet"]  # fmt: skip
    first = subprocess.run(argv, capture_output=True, text=True, timeout=180, cwd=tmp_path)
    assert first.returncode == 1, first.stdout + first.stderr  # 1: some runs raised
    assert "6 runs (2 seeds), 0 already" in first.stdout
    assert "ran 6: 2 errors" in first.stdout

    expected = {t.key: t for t in plan(parse_spec(SPEC))}
    rows = {r["key"]: r for r in ResultTable(table).rows}
    assert set(rows) == set(expected)
    ok = [r for r in rows.values() if r["status"] == "ok"]
    bad = [r for r in rows.values() if r["status"] == "error"]
    assert len(ok) == 4 and len(bad) == 2
    for r in ok:
        assert r["p.kp"] in ("1.5", "2.5") and float(r["sim_s"]) > 2.0
        assert r["passed"] in ("True", "False") and r["c.quad1.peak_tilt_deg"]
    for r in bad:
        assert r["p.hl_rate_hz"] == "7.0"
        assert r["error"].startswith("SimSetupError: --hl-rate must be 10–100 Hz")
        assert "Traceback (most recent call last)" in r["traceback"]
        assert "build_run" in r["traceback"]
    ran_on = {int(r["worker"].rpartition(":")[2]) for r in ok}
    assert ran_on and ran_on <= worker_pids, (ran_on, worker_pids)  # on the cluster's workers

    before = table.read_bytes()
    again = subprocess.run(argv, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "6 already in" in again.stdout and "0 to run" in again.stdout
    assert table.read_bytes() == before
