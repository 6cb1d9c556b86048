"""A trial's objective from its per-seed rows: one scalar to minimise, lexicographic by
construction.

``maximize = "success"`` with ``then_minimize = METRIC`` (or ``then_maximize``) is encoded as

    J = (1 − k/n) + σ(±M / M_ref) / (n + 1)

with k of n seeds passed, M the median of the metric over the passing seeds, σ the logistic
function (strictly increasing, into (0, 1)) and M_ref the spec's ``scale`` (a typical size of
the metric). One more passing seed lowers J by 1/n, more than any change of the second term
(< 1/(n + 1)) can raise it, so J orders trials by success first and by the metric only among
equal success: the lexicographic order exactly, as one number that TPE can model. No passing
seed: σ = 1. Multi-objective Optuna would return a Pareto front, not the single lexicographic
best, and its samplers need more trials for the same budget. A lone metric objective
(``minimize = METRIC``) is J = ±median over every run that did not raise. Pure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

PENALTY = 1e6  # J of a trial whose runs all raised, or whose lone metric is undefined


@dataclass(frozen=True)
class Objective:
    primary: str  # "success" or a metric column (m.NAME / c.NAME)
    maximize: bool
    then: str | None = None  # secondary metric column (only with primary "success")
    then_maximize: bool = False
    scale: float = 1.0  # M_ref [the metric's unit]

    def describe(self) -> str:
        name = self.primary.removeprefix("m.")
        if self.primary == "success":
            first = f"{'maximise' if self.maximize else 'minimise'} success (passing seeds)"
        else:
            first = f"{'maximise' if self.maximize else 'minimise'} the median {name}"
        if self.then is None:
            return first
        verb = "maximise" if self.then_maximize else "minimise"
        return f"{first}, then {verb} the median {self.then.removeprefix('m.')} of those seeds"


def _f(v: object) -> float:
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.nan


def _median(vals: Sequence[float]) -> float:
    fin = sorted(v for v in vals if math.isfinite(v))
    if not fin:
        return math.nan
    m = len(fin) // 2
    return fin[m] if len(fin) % 2 else 0.5 * (fin[m - 1] + fin[m])


def _passed(row: Mapping[str, object]) -> bool:
    return row.get("status") == "ok" and row.get("passed") in (True, "True")


def value(obj: Objective, rows: Sequence[Mapping[str, object]]) -> float:
    """J of a trial (lower is better) from its rows, one per seed."""
    n = len(rows)
    if n == 0:
        return PENALTY
    if obj.primary != "success":
        ok = [_f(r.get(obj.primary)) for r in rows if r.get("status") == "ok"]
        m = _median(ok)
        if not math.isfinite(m):
            return PENALTY
        return -m if obj.maximize else m
    k = sum(_passed(r) for r in rows)
    j = 1.0 - k / n if obj.maximize else k / n
    if obj.then is None:
        return j
    m = _median([_f(r.get(obj.then)) for r in rows if _passed(r)])
    if not math.isfinite(m):
        return j + 1.0 / (n + 1)
    z = (m if not obj.then_maximize else -m) / obj.scale
    sig = 1.0 / (1.0 + math.exp(-max(-700.0, min(700.0, z))))
    return j + sig / (n + 1)
