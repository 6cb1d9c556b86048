"""The results table: one CSV row per run, appended as runs finish, read back for resume/report.

CSV rather than Parquet: a row is appended (and flushed) the moment its run ends, so a sweep
killed at any point keeps every finished run and resumes from there; Parquet files cannot be
appended to (it would mean a part file per run or rewriting the file), and would add pyarrow
(~40 MB) for tables of at most a few thousand rows that any tool reads as CSV.

Columns: ``key, scenario, seed, block, status`` (ok | error), ``passed``, ``reproduced`` (the
scenario's expected outcome was seen: a diverging scenario "passes" by failing), ``wall_s``,
``sim_s``, ``log``, ``worker``, then ``p.NAME`` per parameter, ``c.NAME`` and ``c.NAME.ok`` per
criterion, ``m.NAME`` per metric, and ``error``/``traceback`` for a run that raised. A row with a
column the header lacks rewrites the file with the wider header (atomically: a temporary
file, then a rename). Lists (per-axis gains) are written "x,y,z".
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from firmware_emu.sweep.errors import TableError

BASE = ("key", "scenario", "seed", "block", "status", "passed", "reproduced", "wall_s",
        "sim_s", "log", "worker")  # fmt: skip
TAIL = ("error", "traceback")


def cell(v: Any) -> str:
    """A value as the table's text: lists "x,y,z", floats round-trip (nan, inf as such)."""
    if v is None:
        return ""
    if isinstance(v, list | tuple):
        return ",".join(cell(x) for x in v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)
    return str(v)


def _order(cols: Iterable[str]) -> list[str]:
    rest = sorted(c for c in cols if c not in BASE and c not in TAIL)
    groups = [c for p in ("p.", "c.", "m.") for c in rest if c.startswith(p)]
    other = [c for c in rest if c not in groups]
    return [*BASE, *groups, *other, *TAIL]


class ResultTable:
    """A sweep's CSV at ``path`` (created on the first row)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.header: list[str] = []
        self.rows: list[dict[str, str]] = []
        if path.exists() and path.stat().st_size:
            with path.open(newline="") as f:
                reader = csv.DictReader(f)
                self.header = list(reader.fieldnames or [])
                if "key" not in self.header or "status" not in self.header:
                    raise TableError(
                        f"{path}: not a sweep table (no key/status columns); "
                        "give another --out or move the file away"
                    )
                self.rows = [dict(r) for r in reader]

    def keys(self, errors: bool = True) -> set[str]:
        """The keys that have a row (``errors=False``: the ok rows only)."""
        return {r["key"] for r in self.rows if errors or r["status"] == "ok"}

    def append(self, row: Mapping[str, Any]) -> None:
        """Add a run's row; a newer row of the same key replaces the older (retried errors)."""
        text = {k: cell(v) for k, v in row.items()}
        replaced = any(r["key"] == text["key"] for r in self.rows)
        self.rows = [r for r in self.rows if r["key"] != text["key"]] + [text]
        if replaced or not set(text) <= set(self.header):
            self.header = _order(set(self.header) | set(text))
            self._rewrite()
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists() or not self.path.stat().st_size
        with self.path.open("a", newline="") as f:
            w = csv.DictWriter(f, self.header, restval="")
            if new:
                w.writeheader()
            w.writerow(text)

    def _rewrite(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, self.header, restval="")
            w.writeheader()
            w.writerows(self.rows)
        os.replace(tmp, self.path)
