"""What a sweep found: per parameter combination the success rate and each metric's median and
interquartile range, as a text table and as a line figure (one axis) or heatmap (two).

Pure but for `plot_*` (matplotlib, imported there): table rows (text, as `table.ResultTable`
reads them) in, `GroupStats` out. Success = runs that passed / runs (an error row counts as a
run that did not pass, and is counted apart). Statistics are over the runs without an error,
NaN values left out (a metric a run did not reach, e.g. no capture).
"""

from __future__ import annotations

import fnmatch
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_emu.sweep.errors import SweepError

Row = Mapping[str, str]


@dataclass(frozen=True)
class Stat:
    median: float
    q1: float
    q3: float
    n: int  # finite values

    def text(self) -> str:
        if self.n == 0:
            return "-"
        return f"{self.median:.4g} [{self.q1:.4g}–{self.q3:.4g}]"


@dataclass(frozen=True)
class GroupStats:
    params: dict[str, str]  # parameter column (scenario, p.*) → value
    runs: int
    errors: int
    passed: int
    stats: dict[str, Stat]

    @property
    def success(self) -> float:
        return self.passed / self.runs if self.runs else math.nan


def param_columns(rows: Sequence[Row]) -> list[str]:
    cols = {c for r in rows for c in r if c.startswith("p.")}
    return ["scenario", *sorted(cols)]


def varying(rows: Sequence[Row]) -> list[str]:
    """The parameter columns that take more than one value in ``rows``."""
    return [c for c in param_columns(rows) if len({r.get(c, "") for r in rows}) > 1]


def value_columns(rows: Sequence[Row]) -> list[str]:
    """Criterion values and metrics (c.NAME, m.NAME; not the c.NAME.ok flags)."""
    cols = {c for r in rows for c in r if c.startswith(("c.", "m.")) and not c.endswith(".ok")}
    return sorted(cols, key=lambda c: (not c.startswith("c."), c))


def pick(rows: Sequence[Row], patterns: Sequence[str]) -> list[str]:
    """The value columns matching the glob ``patterns`` (with or without the c./m. prefix)."""
    cols = value_columns(rows)
    out: list[str] = []
    for p in patterns:
        hit = [c for c in cols if fnmatch.fnmatch(c, p) or fnmatch.fnmatch(c[2:], p)]
        if not hit:
            raise SweepError(f"no metric matches {p!r}; the table has: {', '.join(cols)}")
        # a criterion's value is also a metric: keep the metric (NaN, not inf, when not reached)
        hit = [c for c in hit if not (c.startswith("c.") and f"m.{c[2:]}" in hit)]
        out += [c for c in hit if c not in out]
    return out


def _float(s: str | None) -> float:
    try:
        return float(s) if s else math.nan
    except ValueError:
        return math.nan


def stat(values: Sequence[float]) -> Stat:
    a = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if not a.size:
        return Stat(math.nan, math.nan, math.nan, 0)
    q1, med, q3 = np.percentile(a, [25, 50, 75])
    return Stat(float(med), float(q1), float(q3), int(a.size))


def filter_rows(rows: Sequence[Row], where: Sequence[str]) -> list[Row]:
    """Rows whose columns equal the ``COL=VALUE`` filters (COL with or without ``p.``)."""
    out = list(rows)
    for w in where:
        col, sep, val = w.partition("=")
        if not sep:
            raise SweepError(f"--where needs COL=VALUE, got {w!r}")
        cols = set().union(*(r.keys() for r in rows)) if rows else set()
        name = col if col in cols else f"p.{col}"
        if name not in cols:
            raise SweepError(f"--where {w!r}: no column {col!r}")
        out = [r for r in out if r.get(name, "") == val]
    return out


def group(
    rows: Sequence[Row], metrics: Sequence[str], by: Sequence[str] | None = None
) -> list[GroupStats]:
    """One `GroupStats` per combination of ``by`` (default: every parameter column)."""
    cols = list(by) if by is not None else param_columns(rows)
    groups: dict[tuple[str, ...], list[Row]] = {}
    for r in rows:
        groups.setdefault(tuple(r.get(c, "") for c in cols), []).append(r)
    out = []
    for k, rs in groups.items():
        ok = [r for r in rs if r.get("status") == "ok"]
        st = {m: stat([_float(r.get(m)) for r in ok]) for m in metrics}
        passed = sum(r.get("passed") == "True" for r in ok)
        out.append(
            GroupStats(dict(zip(cols, k, strict=True)), len(rs), len(rs) - len(ok), passed, st)
        )
    return out


def _label(params: Mapping[str, str], cols: Sequence[str]) -> str:
    """The parameters a combination sets, of those that vary (unset ones left out)."""
    return " ".join(f"{c.removeprefix('p.')}={params[c]}" for c in cols if params.get(c)) or "all"


def report_text(rows: Sequence[Row], metrics: Sequence[str]) -> str:
    """The table: a line per parameter combination (named by the columns that vary)."""
    if not rows:
        return "no rows"
    show = varying(rows) or ["scenario"]
    gs = sorted(group(rows, metrics), key=lambda g: [_sort_key(g.params.get(c, "")) for c in show])
    labels = [_label(g.params, show) for g in gs]
    w = max(len(s) for s in [*labels, "parameters"])
    head = f"{'parameters':<{w}}  {'runs':>4} {'err':>3} {'success':>7}"
    head += "".join(f"  {m + ' median [IQR]':<30}" for m in metrics)
    lines = [head]
    for lab, g in zip(labels, gs, strict=True):
        line = f"{lab:<{w}}  {g.runs:>4} {g.errors:>3} {g.success:>7.0%}"
        line += "".join(f"  {g.stats[m].text():<30}" for m in metrics)
        lines.append(line)
    return "\n".join(lines)


def _sort_key(v: str) -> tuple[int, float, str]:
    f = _float(v)
    return (0, f, "") if math.isfinite(f) else (1, 0.0, v)


def _axis_col(rows: Sequence[Row], name: str) -> str:
    col = name if name in param_columns(rows) else f"p.{name}"
    if col not in param_columns(rows):
        known = ", ".join(c.removeprefix("p.") for c in param_columns(rows))
        raise SweepError(f"no parameter {name!r} in the table; parameters: {known}")
    return col


def plot_lines(rows: Sequence[Row], x: str, metric: str | None, out: Path, title: str = "") -> Path:
    """Success rate (and ``metric``'s median with its IQR) against axis ``x``, a line per
    combination of the other parameters that vary."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xc = _axis_col(rows, x)
    rows = [r for r in rows if r.get(xc, "")]
    others = [c for c in varying(rows) if c != xc]
    metrics = [metric] if metric else []
    gs = group(rows, metrics, [xc, *others])
    lines: dict[str, list[GroupStats]] = {}
    for g in gs:
        lines.setdefault(_label(g.params, others), []).append(g)
    n = 2 if metric else 1
    fig, axes = plt.subplots(n, 1, figsize=(8, 3.2 * n + 0.6), sharex=True, squeeze=False)
    for lab, pts in sorted(lines.items()):
        pts.sort(key=lambda g: _sort_key(g.params[xc]))
        xs = [_float(g.params[xc]) for g in pts]
        runs = sum(g.runs for g in pts)
        axes[0][0].plot(xs, [100 * g.success for g in pts], "o-", label=f"{lab} ({runs} runs)")
        if metric:
            st = [g.stats[metric] for g in pts]
            med = np.array([s.median for s in st])
            err = np.array([[s.median - s.q1 for s in st], [s.q3 - s.median for s in st]])
            axes[1][0].errorbar(xs, med, yerr=err, fmt="o-", capsize=3)
    axes[0][0].set_ylabel("success [%]")
    axes[0][0].set_ylim(-5, 105)
    axes[0][0].grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="best")
    if metric:
        axes[1][0].set_ylabel(f"{metric.removeprefix('m.').removeprefix('c.')}\nmedian, IQR")
        axes[1][0].grid(alpha=0.3)
    axes[-1][0].set_xlabel(xc.removeprefix("p."))
    fig.suptitle(title or f"sweep: success against {xc.removeprefix('p.')}")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_heatmap(
    rows: Sequence[Row], x: str, y: str, metric: str | None, out: Path, title: str = ""
) -> Path:
    """Success rate (or ``metric``'s median) over axes ``x`` × ``y``, pooled over the rest."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xc, yc = _axis_col(rows, x), _axis_col(rows, y)
    rows = [r for r in rows if r.get(xc, "") and r.get(yc, "")]
    gs = group(rows, [metric] if metric else [], [xc, yc])
    xv = sorted({g.params[xc] for g in gs}, key=_sort_key)
    yv = sorted({g.params[yc] for g in gs}, key=_sort_key)
    z = np.full((len(yv), len(xv)), np.nan)
    for g in gs:
        val = g.stats[metric].median if metric else 100 * g.success
        z[yv.index(g.params[yc]), xv.index(g.params[xc])] = val
    fig, ax = plt.subplots(figsize=(1.0 + 0.9 * len(xv), 1.2 + 0.6 * len(yv)))
    im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
    for (i, j), v in np.ndenumerate(z):
        if math.isfinite(v):
            ax.text(j, i, f"{v:.3g}", ha="center", va="center", color="w", fontsize=8)
    ax.set_xticks(range(len(xv)), xv, rotation=45, ha="right")
    ax.set_yticks(range(len(yv)), yv)
    ax.set_xlabel(xc.removeprefix("p."))
    ax.set_ylabel(yc.removeprefix("p."))
    fig.colorbar(im, label=(metric or "success [%]").removeprefix("m.").removeprefix("c."))
    pooled = [c.removeprefix("p.") for c in varying(rows) if c not in (xc, yc)]
    ax.set_title(title or ("pooled over " + ", ".join(pooled) if pooled else "sweep"), fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
