"""The soak from the command line: fly (or analyse a finished soak again), report, exit status.

    .venv/bin/python -m benchmarks.soak [--duration 600] [--out DIR] [--seed N] [--json]
    .venv/bin/python -m benchmarks.soak --analyse DIR     # the logs and run.pickle of a soak

Exit status 0 when every check holds (`report.checks`), 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import tempfile
import time
from pathlib import Path

from benchmarks.soak.analysis import analyse
from benchmarks.soak.report import checks, report_lines
from benchmarks.soak.run import fly


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m benchmarks.soak",
        description="Two vehicles fly a repeating pattern over ptys under faults, every loss "
        "counted.",
    )
    ap.add_argument("--duration", type=float, default=600.0, help="seconds of flight [600]")
    ap.add_argument("--out", type=Path, default=None, help="where the logs go [a temp dir]")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json", action="store_true", help="print the result as JSON last")
    ap.add_argument("--analyse", type=Path, default=None, metavar="DIR",
                    help="analyse a finished soak again (its run.pickle); fly nothing")  # fmt: skip
    a = ap.parse_args(argv)
    if a.duration < 30.0:
        ap.error("--duration must be at least 30 s (the faults are placed in proportion)")
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    if a.analyse is not None:
        out = a.analyse
        with (out / "run.pickle").open("rb") as f:
            run = pickle.load(f)
        a.duration = run["duration_s"]
    else:
        out = a.out or Path(tempfile.mkdtemp(prefix="quadlink-soak-"))
        out.mkdir(parents=True, exist_ok=True)
        run = fly(a.duration, out, a.seed)
        with (out / "run.pickle").open("wb") as f:  # analyse again without flying: --analyse
            pickle.dump(run, f)
    r = analyse(run)
    r["wall_s"] = round(time.monotonic() - t0, 1)
    r["load_average"] = [round(load0, 2), round(os.getloadavg()[0], 2)]
    r["logs"] = str(out)
    cs = checks(r, a.duration)
    r["checks"] = [{"check": c, "ok": ok, "detail": d} for c, ok, d in cs]
    print("\n".join(report_lines(r, cs, a.duration)))
    if a.json:
        print(json.dumps(r, default=str))
    return 0 if all(ok for _, ok, _ in cs) else 1
