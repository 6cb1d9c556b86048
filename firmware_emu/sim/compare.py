"""Runs' results side by side (`firmware-emu compare`): records in, rows out, text out. Pure.

A run is what a lockstep log holds of it: its `quadlink` metadata (scenario, seed, gains, HL
rate, autopilot overrides; `firmware-emu sim` writes them) and its one scenario result record
(`SimLog.result`: passed, criteria with limits, metrics). The first run is the baseline; every
other run's value is set against it as a ratio (``×``, run / baseline) when the baseline is
non-zero, else as a difference (``Δ``, run − baseline). Non-finite values (a step that never
settled, a leg the flight did not reach) are logged as "inf"/"nan" (`simlog.wire_number`) and
shown as such: equal to the same, not comparable to a number. Older logs have null there
(``n/a``). Reading the files is the shell's (`cli_sim.cmd_compare`).
"""

from __future__ import annotations

import fnmatch
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from firmware_emu.sim.errors import CompareError

LABELS = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"
# metadata shown as the table's first rows, in this order
INFO_KEYS = ("scenario", "seed", "kp", "kd", "hl_rate_hz", "fw_overrides")


@dataclass(frozen=True)
class RunRecord:
    path: str
    metadata: Mapping[str, str]
    result: Mapping[str, Any]  # the /scenario/result record's payload


def run_from_log(
    path: str, metadata: Mapping[str, str], results: Sequence[Mapping[str, Any]]
) -> RunRecord:
    """A run from what its log holds; refuses a log without exactly one result record."""
    if not results:
        raise CompareError(
            f"{path}: no scenario result record (/scenario/result); only `firmware-emu sim` "
            "logs have one (not `firmware-emu serve` or ground-station logs)"
        )
    if len(results) > 1:
        raise CompareError(f"{path}: {len(results)} scenario result records, expected one")
    r = results[-1]
    if "metrics" not in r or "passed" not in r:
        raise CompareError(f"{path}: the scenario result record has no metrics or verdict")
    return RunRecord(path, dict(metadata), dict(r))


@dataclass(frozen=True)
class Versus:
    """One run's value against the baseline's."""

    kind: Literal["ratio", "diff", "same", "none"]
    value: float = 0.0

    def text(self) -> str:
        if self.kind == "ratio":
            return f"×{self.value:.3g}"
        if self.kind == "diff":
            return f"Δ{self.value:+.3g}"
        return "=" if self.kind == "same" else "—"


def versus(base: float | None, value: float | None) -> Versus:
    if base is None or value is None:
        return Versus("none")
    if value == base:  # also inf against inf (both never settled)
        return Versus("same")
    if not (math.isfinite(base) and math.isfinite(value)):
        return Versus("none")
    if base != 0.0:
        return Versus("ratio", value / base)
    return Versus("diff", value - base)


@dataclass(frozen=True)
class Row:
    name: str
    kind: Literal["info", "criterion", "metric"]
    limit: str  # "<= 0.1" for a criterion, else ""
    cells: tuple[str, ...]  # per run, formatted
    values: tuple[float | None, ...]  # per run (None: text, missing or non-finite)
    ok: tuple[bool | None, ...]  # per run, criteria only
    vs: tuple[Versus, ...]  # per run after the baseline

    @property
    def changed(self) -> bool:
        return len(set(self.cells)) > 1


def _info(key: str, run: RunRecord) -> str:
    v = run.metadata.get(key, run.result.get(key))
    if v is None:
        return "?"  # an older log, or not written by `firmware-emu sim`
    if key == "fw_overrides":
        try:
            fw = json.loads(str(v))
        except ValueError:
            return str(v)
        if not fw:
            return "none"
        return " ".join(f"{k}={_plain(x)}" for k, x in sorted(fw.items()))
    return str(v)


def _plain(v: Any) -> str:
    if isinstance(v, list | tuple):
        return ",".join(_plain(x) for x in v)
    return f"{v:g}" if isinstance(v, float) else str(v)


def _num(v: Any) -> float | None:
    if isinstance(v, str) and v in ("inf", "-inf", "nan"):  # `simlog.wire_number`
        return float(v)
    if isinstance(v, bool) or not isinstance(v, int | float):
        return None
    return float(v)


def _fmt(v: float | None, missing: bool) -> str:
    if missing:
        return "—"
    return "n/a" if v is None else f"{v:.4g}"


def _numeric_row(
    name: str,
    kind: Literal["criterion", "metric"],
    limit: str,
    raw: Sequence[tuple[bool, Any]],  # per run: (present, value)
    ok: tuple[bool | None, ...],
) -> Row:
    values = tuple(_num(v) if present else None for present, v in raw)
    cells = []
    for (present, _v), x, passed in zip(raw, values, ok, strict=True):
        text = _fmt(x, not present)
        if passed is not None:
            text += " PASS" if passed else " FAIL"
        cells.append(text)
    vs = tuple(versus(values[0], x) for x in values[1:])
    return Row(name, kind, limit, tuple(cells), values, ok, vs)


def compare_rows(runs: Sequence[RunRecord]) -> list[Row]:
    """Info rows (metadata, verdict), then a row per criterion, then per other metric."""
    if not runs:
        return []
    n = len(runs)
    none_vs = tuple(Versus("none") for _ in range(n - 1))
    rows: list[Row] = []
    for key in INFO_KEYS:
        cells = tuple(_info(key, r) for r in runs)
        rows.append(Row(key, "info", "", cells, (None,) * n, (None,) * n, none_vs))
    verdict = tuple("PASS" if r.result.get("passed") else "FAIL" for r in runs)
    rows.append(Row("result", "info", "", verdict, (None,) * n, (None,) * n, none_vs))
    crit: dict[str, dict[str, Any]] = {}
    per_run: list[dict[str, dict[str, Any]]] = []
    for r in runs:
        mine = {c["name"]: c for c in r.result.get("criteria", ())}
        per_run.append(mine)
        for name, c in mine.items():
            crit.setdefault(name, c)
    for name, c0 in crit.items():
        raw = [(name in mine, mine.get(name, {}).get("value")) for mine in per_run]
        ok = tuple(bool(mine[name]["ok"]) if name in mine else None for mine in per_run)
        limit = f"{c0.get('op', '<=')} {_fmt(_num(c0.get('limit')), False)}"
        rows.append(_numeric_row(name, "criterion", limit, raw, ok))
    names = sorted({k for r in runs for k in r.result["metrics"]} - set(crit))
    for name in names:
        raw = [(name in r.result["metrics"], r.result["metrics"].get(name)) for r in runs]
        rows.append(_numeric_row(name, "metric", "", raw, (None,) * n))
    return rows


def select_rows(
    rows: Sequence[Row], match: str | None = None, changed_only: bool = False
) -> list[Row]:
    """Info rows always; numeric rows whose name matches ``match`` (a glob) and, with
    ``changed_only``, that differ from the baseline in some run."""
    out = []
    for row in rows:
        if row.kind != "info":
            if match is not None and not fnmatch.fnmatchcase(row.name, match):
                continue
            if changed_only and not row.changed:
                continue
        out.append(row)
    return out


def format_table(runs: Sequence[RunRecord], rows: Sequence[Row]) -> str:
    """The rows as text: a legend of the runs, then metric | limit | A | B | B vs A | …"""
    n = len(runs)
    labels = [LABELS[i] if i < len(LABELS) else f"R{i}" for i in range(n)]
    lines = [f"{labels[0]} (baseline) = {runs[0].path}"]
    lines += [f"{labels[i]} = {runs[i].path}" for i in range(1, n)]
    lines.append(
        "vs A: ×r = run / baseline (baseline non-zero), Δd = run − baseline (baseline 0), "
        "= same, — not comparable (missing, inf/nan against a number, n/a: null in older logs)"
    )
    scenarios = {str(r.metadata.get("scenario", r.result.get("name", "?"))) for r in runs}
    if len(scenarios) > 1:
        lines.append(f"note: different scenarios ({', '.join(sorted(scenarios))})")
    header = ["metric", "limit", labels[0]]
    for lab in labels[1:]:
        header += [lab, f"{lab} vs {labels[0]}"]
    table = [header]
    for row in rows:
        cells = [row.name, row.limit, row.cells[0]]
        for i in range(1, n):
            cells += [row.cells[i], "" if row.kind == "info" else row.vs[i - 1].text()]
        table.append(cells)
    widths = [max(len(r[j]) for r in table) for j in range(len(header))]
    for k, r in enumerate(table):
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def compare_table(
    runs: Sequence[RunRecord], match: str | None = None, changed_only: bool = False
) -> str:
    return format_table(runs, select_rows(compare_rows(runs), match, changed_only))
