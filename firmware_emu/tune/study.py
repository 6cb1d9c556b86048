"""The gain search: an Optuna study (TPE) whose trials run on the sweep executor.

Each trial is the spec's seeds at one point of the search space: `sweep.plan` tasks, run on the
`SweepExecutor` (Dask) and recorded in the sweep table like any sweep's rows, so a run already
in the table (a resumed study, the same point asked again) is not flown twice. The study lives
in Optuna's RDB storage (an SQLite file next to the table) and resumes where it stopped; its
first trial is the scenario's defaults (enqueued), so the best trial is never worse than them.
Several trials are in flight at once when the cluster has more workers than the spec has seeds
(TPE with the constant liar). Optuna is imported only here.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from firmware_emu.sweep.executor import SweepExecutor
from firmware_emu.sweep.plan import RunTask, make_task
from firmware_emu.sweep.table import ResultTable
from firmware_emu.tune.errors import StudyMismatchError, TuneError
from firmware_emu.tune.objective import value
from firmware_emu.tune.spec import TuneSpec


@dataclass(frozen=True)
class TrialResult:
    number: int
    params: dict[str, Any]
    value: float
    rows: Sequence[Mapping[str, Any]]  # one per seed, in seed order
    default: bool


@dataclass(frozen=True)
class TuneResult:
    spec: TuneSpec
    best: TrialResult
    default: TrialResult | None
    trials: int  # complete trials in the study


def trial_tasks(spec: TuneSpec, params: Mapping[str, Any]) -> list[RunTask]:
    """The runs of one point: the fixed parameters and ``params``, at every seed."""
    p = {**spec.fixed, **params}
    return [make_task(spec.scenario, p, s, f"tune:{spec.name}") for s in spec.seeds]


def fingerprint(spec: TuneSpec) -> str:
    """What a stored study must share with the spec to be resumed by it."""
    return json.dumps(
        {
            "scenario": spec.scenario,
            "seeds": list(spec.seeds),
            "fixed": spec.fixed,
            "search": {k: [d.kind, d.low, d.high, list(d.choices)] for k, d in spec.search.items()},
            "objective": spec.objective.__dict__,
        },
        sort_keys=True,
    )


def _distributions(spec: TuneSpec) -> dict[str, Any]:
    from optuna.distributions import (
        CategoricalDistribution,
        FloatDistribution,
        IntDistribution,
    )

    out: dict[str, Any] = {}
    for name, d in spec.search.items():
        if d.kind == "choice":
            out[name] = CategoricalDistribution(list(d.choices))
        elif d.kind == "integer":
            out[name] = IntDistribution(int(d.low), int(d.high))
        else:
            out[name] = FloatDistribution(d.low, d.high, log=d.kind == "log_uniform")
    return out


def open_study(spec: TuneSpec, storage: Path) -> Any:
    """The spec's study in ``storage`` (created, or loaded and checked to be the same)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage.parent.mkdir(parents=True, exist_ok=True)
    sampler = optuna.samplers.TPESampler(seed=spec.sampler_seed, constant_liar=True)
    study = optuna.create_study(
        study_name=spec.name,
        storage=f"sqlite:///{storage}",
        direction="minimize",
        sampler=sampler,
        load_if_exists=True,
    )
    fp = fingerprint(spec)
    old = study.user_attrs.get("spec")
    if old is None:
        study.set_user_attr("spec", fp)
        study.set_user_attr("objective", spec.objective.describe())
        study.enqueue_trial(dict(spec.defaults), user_attrs={"default": True})
    elif old != fp:
        raise StudyMismatchError(
            f"{storage}: study {spec.name!r} was made by another spec (search space, seeds, "
            "fixed parameters or objective differ); rename the spec's name or use another --out"
        )
    return study


def _rows(
    tasks: Sequence[RunTask], table: ResultTable, executor: SweepExecutor
) -> dict[str, Mapping[str, Any]]:
    have = {r["key"]: r for r in table.rows}
    out: dict[str, Mapping[str, Any]] = {t.key: have[t.key] for t in tasks if t.key in have}
    todo = {t.key: t for t in tasks if t.key not in have}  # two trials may ask the same point
    for task, row in executor.rows(list(todo.values())):
        table.append(row)
        out[task.key] = row
    return out


def _result(spec: TuneSpec, trial: Any, table: ResultTable) -> TrialResult:
    have = {r["key"]: r for r in table.rows}
    rows = [have[t.key] for t in trial_tasks(spec, trial.params) if t.key in have]
    return TrialResult(
        trial.number, dict(trial.params), float(trial.value), rows,
        bool(trial.user_attrs.get("default")),
    )  # fmt: skip


def tune(
    spec: TuneSpec,
    table: ResultTable,
    executor: SweepExecutor,
    storage: Path,
    trials: int | None = None,
    progress: bool = True,
) -> TuneResult:
    """Add ``trials`` (default the spec's) trials to the study and return its best."""
    study = open_study(spec, storage)
    dists = _distributions(spec)
    n = spec.trials if trials is None else trials
    batch = max(1, math.ceil(executor.n_workers / len(spec.seeds)))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, unit="trial", desc=f"tune {spec.name}", file=sys.stderr)
    done = 0
    try:
        while done < n:
            asked = [study.ask(dists) for _ in range(min(batch, n - done))]
            tasks = {t.number: trial_tasks(spec, t.params) for t in asked}
            rows = _rows([x for ts in tasks.values() for x in ts], table, executor)
            for t in asked:
                trial_rows = [rows[x.key] for x in tasks[t.number]]
                j = value(spec.objective, trial_rows)
                t.set_user_attr(
                    "passed", sum(r.get("passed") in (True, "True") for r in trial_rows)
                )
                study.tell(t, j)
                done += 1
                if bar is not None:
                    bar.set_postfix(best=f"{study.best_value:.4g}", refresh=False)
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    _check_metrics(spec, table)
    complete = [t for t in study.trials if t.value is not None]
    default = next((t for t in complete if t.user_attrs.get("default")), None)
    return TuneResult(
        spec,
        _result(spec, study.best_trial, table),
        None if default is None else _result(spec, default, table),
        len(complete),
    )


def _check_metrics(spec: TuneSpec, table: ResultTable) -> None:
    obj = spec.objective
    cols = set().union(*(r.keys() for r in table.rows if r.get("status") == "ok"))
    for m in (obj.primary, obj.then):
        if m is not None and m != "success" and cols and m not in cols:
            known = sorted(
                c[2:] for c in cols if c.startswith(("m.", "c.")) and not c.endswith(".ok")
            )
            raise TuneError(f"the objective's metric {m[2:]!r} is in no run's row; "
                            f"metrics: {', '.join(known)}")  # fmt: skip


def describe_best(result: TuneResult) -> str:
    """The best gains, their objective against the defaults', and their per-seed results."""
    spec, best = result.spec, result.best
    obj = spec.objective
    lines = [f"objective: {obj.describe()} (J, lower is better; {result.trials} trials)"]
    if result.default is not None:
        lines.append(f"defaults (trial {result.default.number}): J = {result.default.value:.6g}  "
                     + _params(result.default.params))  # fmt: skip
    lines.append(f"best     (trial {best.number}): J = {best.value:.6g}  {_params(best.params)}")
    metric = obj.then or (None if obj.primary == "success" else obj.primary)
    lines.append(f"  {'seed':>4}  {'passed':<6}  {(metric or '')[2:]:<24}  failed criteria")
    for r in best.rows:
        passed = r.get("passed") in (True, "True")
        failed = [k[2:-3] for k, v in r.items() if k.endswith(".ok") and v in (False, "False")]
        if r.get("status") == "error":
            failed = [str(r.get("error", "error"))]
        mv = r.get(metric, "") if metric else ""
        lines.append(f"  {r['seed']:>4}  {('yes' if passed else 'no'):<6}  {_fmt(mv):<24}  "
                     + ", ".join(failed))  # fmt: skip
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    try:
        return f"{float(v):.4g}"
    except (TypeError, ValueError):
        return str(v)


def _params(p: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {_fmt(v)}" for k, v in sorted(p.items()))
