"""`firmware-emu sweep` and `firmware-emu tune`: many lockstep runs on Dask, and the gain search.

firmware-emu sweep SPEC.toml [--out TABLE.csv] [--scheduler tcp://HOST:8786] [--workers N]
                             [--seeds N] [--logs DIR] [--retry-errors] [--dry-run] [--quiet]
firmware-emu sweep report TABLE.csv [--x AXIS [--y AXIS]] [--metric NAME ...] [--figure PNG]
                                    [--where COL=VALUE ...]
firmware-emu tune SPEC.toml [--out TABLE.csv] [--scheduler ...] [--workers N] [--trials N]

The spec is refused (line and reason) before any worker starts. Exit status: 0, 1 if some run
raised (its error row has the traceback; `--retry-errors` runs it again), 2 if refused. Dask
and Optuna are imported only when a command runs, so `firmware-emu --help` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

DEFAULT_DIR = Path("logs") / "sweeps"


def _table_path(spec_path: Path, spec_out: str | None, out: str | None) -> Path:
    if out:
        return Path(out)
    if spec_out:
        return Path(spec_out)
    return DEFAULT_DIR / f"{spec_path.stem}.csv"


def _read_spec(path: Path) -> str:
    """The spec's text; a file that cannot be read, or is not UTF-8 (TOML is), is refused as a
    `SpecError` (exit 2 with the reason, as any bad spec)."""
    from firmware_emu.sweep.errors import SpecError

    try:
        return path.read_text(encoding="utf-8")
    except OSError as e:
        raise SpecError(str(path), 0, f"cannot read it: {e.strerror}") from None
    except UnicodeDecodeError as e:
        line = path.read_bytes()[: e.start].count(b"\n") + 1
        raise SpecError(str(path), line, f"not UTF-8 (byte {e.start}); TOML is UTF-8") from None


def _executor(args: argparse.Namespace) -> Any:
    from firmware_emu.sweep.executor import SweepExecutor

    ex = SweepExecutor(args.scheduler, args.workers)
    where = args.scheduler or f"local cluster {ex.address}"
    print(f"dask: {where}, {ex.n_workers} workers", file=sys.stderr)
    return ex


def cmd_sweep(args: argparse.Namespace) -> int:
    if args.what[0] == "report":
        return cmd_report(args)
    if len(args.what) != 1:
        print("firmware-emu sweep: give one SPEC.toml (or: sweep report TABLE.csv)",
              file=sys.stderr)  # fmt: skip
        return 2
    from firmware_emu.sweep.errors import SweepError
    from firmware_emu.sweep.executor import run_sweep, todo
    from firmware_emu.sweep.plan import plan
    from firmware_emu.sweep.spec import parse_spec
    from firmware_emu.sweep.table import ResultTable

    path = Path(args.what[0])
    try:
        spec = parse_spec(_read_spec(path), str(path))
        if args.seeds is not None:
            if args.seeds < 1:
                raise SweepError(f"--seeds needs N >= 1, got {args.seeds}")
            spec = type(spec)(**{**spec.__dict__, "seeds": tuple(range(args.seeds))})
        tasks = plan(spec, log_dir=args.logs)
        table = ResultTable(_table_path(path, spec.out, args.out))
    except SweepError as e:
        print(f"firmware-emu sweep: {e}", file=sys.stderr)
        return 2
    work = todo(tasks, table, args.retry_errors)
    print(f"{spec.name or path.stem}: {len(tasks)} runs ({len(spec.seeds)} seeds), "
          f"{len(tasks) - len(work)} already in {table.path}, {len(work)} to run")  # fmt: skip
    if args.dry_run or not work:
        return 0
    with _executor(args) as ex:
        s = run_sweep(tasks, table, ex, args.retry_errors, progress=not args.quiet)
    print(f"ran {s.ran}: {s.errors} errors, {s.failed} failed criteria; table {table.path}")
    return 1 if s.errors else 0


def cmd_report(args: argparse.Namespace) -> int:
    from firmware_emu.sweep.errors import SweepError
    from firmware_emu.sweep.report import (
        filter_rows,
        pick,
        plot_heatmap,
        plot_lines,
        report_text,
        value_columns,
    )
    from firmware_emu.sweep.table import ResultTable

    if len(args.what) != 2:
        print("firmware-emu sweep report: give one TABLE.csv", file=sys.stderr)
        return 2
    path = Path(args.what[1])
    try:
        if not path.is_file():
            raise SweepError(f"{path}: no such table")
        rows = filter_rows(ResultTable(path).rows, args.where)
        metrics = pick(rows, args.metric) if args.metric else value_columns(rows)[:3]
        print(report_text(rows, metrics))
        if args.x:
            fig = Path(args.figure) if args.figure else path.with_suffix(".png")
            m = metrics[0] if metrics and args.metric else None
            if args.y:
                plot_heatmap(rows, args.x, args.y, m, fig, args.title)
            else:
                plot_lines(rows, args.x, m, fig, args.title)
            print(f"figure: {fig}")
    except SweepError as e:
        print(f"firmware-emu sweep report: {e}", file=sys.stderr)
        return 2
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    from firmware_emu.sweep.errors import SweepError
    from firmware_emu.sweep.table import ResultTable
    from firmware_emu.tune.errors import TuneError
    from firmware_emu.tune.spec import parse_tune_spec
    from firmware_emu.tune.study import describe_best, tune

    path = Path(args.spec)
    try:
        spec = parse_tune_spec(_read_spec(path), str(path))
        table = ResultTable(_table_path(path, spec.out, args.out))
    except (SweepError, TuneError) as e:
        print(f"firmware-emu tune: {e}", file=sys.stderr)
        return 2
    storage = table.path.with_suffix(".optuna.sqlite3")
    print(f"{spec.name}: {spec.trials if args.trials is None else args.trials} trials × "
          f"{len(spec.seeds)} seeds; runs in {table.path}, study in {storage}")  # fmt: skip
    with _executor(args) as ex:
        result = tune(spec, table, ex, storage, trials=args.trials, progress=not args.quiet)
    print(describe_best(result))
    return 0


def _cluster_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default=None, help="results table (default: the spec's `out`, "
                   "else logs/sweeps/SPEC.csv); runs it already has are skipped")  # fmt: skip
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:8786",
        help="an existing Dask cluster (default: a local one, a worker per core)",
    )
    p.add_argument("--workers", type=int, default=None, help="local cluster's worker processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def add_command(sub: Any) -> None:
    s = sub.add_parser(
        "sweep",
        help="many lockstep runs from a TOML spec on Dask; `sweep report TABLE` sums them up",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    s.add_argument("what", nargs="+", metavar="SPEC.toml | report TABLE.csv")
    _cluster_args(s)
    s.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 instead of the spec's")
    s.add_argument("--logs", default=None, metavar="DIR", help="write every run's MCAP here")
    s.add_argument("--retry-errors", action="store_true", help="run error rows again")
    s.add_argument("--dry-run", action="store_true", help="check the spec, count, run nothing")
    r = s.add_argument_group("report")
    r.add_argument("--x", default=None, metavar="AXIS", help="figure against this axis")
    r.add_argument("--y", default=None, metavar="AXIS", help="with --x: a heatmap x × y")
    r.add_argument("--metric", action="append", default=[], metavar="NAME",
                   help="metrics to show (glob, e.g. 'capture_time_s' or 'quad1.*'); the "
                   "first goes into the figure beside the success rate")  # fmt: skip
    r.add_argument("--figure", default=None, metavar="PNG", help="default TABLE.png")
    r.add_argument("--title", default="", help="figure title")
    r.add_argument(
        "--where",
        action="append",
        default=[],
        metavar="COL=VALUE",
        help="only rows with this parameter value (e.g. scenario=intercept)",
    )
    s.set_defaults(func=cmd_sweep)
    t = sub.add_parser(
        "tune",
        help="gain search (Optuna TPE) on the sweep executor; the study is resumable",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    t.add_argument("spec", metavar="SPEC.toml")
    _cluster_args(t)
    t.add_argument("--trials", type=int, default=None, help="trials to add (default the spec's)")
    t.set_defaults(func=cmd_tune)
