"""The results table (CSV appended per run, read back, widened) and the report's numbers and
figures, on rows written and read back through real files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from firmware_emu.sweep.errors import SweepError, TableError
from firmware_emu.sweep.report import (
    filter_rows,
    group,
    pick,
    plot_heatmap,
    plot_lines,
    report_text,
    stat,
)
from firmware_emu.sweep.table import ResultTable


def _row(key: str, kp: float, seed: int, passed: bool, t: float, **extra: object) -> dict:
    row = {"key": key, "scenario": "hover", "seed": seed, "status": "ok", "passed": passed,
           "p.kp": kp, "c.quad1.rms_error_m": t, "c.quad1.rms_error_m.ok": passed,
           "m.quad1.rms_error_m": t}  # fmt: skip
    row.update(extra)
    return row


def test_rows_survive_a_reopen_and_a_new_column_widens_the_file(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    t = ResultTable(path)
    t.append(_row("a", 1.0, 0, True, 0.01))
    t.append(_row("b", 1.0, 1, False, math.nan))
    size = path.stat().st_size
    t.append(_row("c", 2.0, 0, True, math.inf, **{"p.kd": [1.0, 1.0, 2.0]}))  # new column
    assert path.stat().st_size > size
    back = ResultTable(path)
    assert back.keys() == {"a", "b", "c"}
    by = {r["key"]: r for r in back.rows}
    assert by["c"]["p.kd"] == "1.0,1.0,2.0" and by["a"]["p.kd"] == ""
    assert by["b"]["m.quad1.rms_error_m"] == "nan" and by["c"]["m.quad1.rms_error_m"] == "inf"
    assert back.header[:5] == ["key", "scenario", "seed", "block", "status"]
    assert back.header[-2:] == ["error", "traceback"]


def test_an_error_row_is_kept_and_a_retry_replaces_it(tmp_path: Path) -> None:
    t = ResultTable(tmp_path / "t.csv")
    tb = "Traceback (most recent call last):\n  ..."
    t.append({"key": "a", "scenario": "hover", "seed": 0, "status": "error", "traceback": tb})
    assert ResultTable(t.path).keys(errors=False) == set()
    t.append(_row("a", 1.0, 0, True, 0.01))
    back = ResultTable(t.path)
    assert [r["status"] for r in back.rows] == ["ok"]


def test_a_file_that_is_not_a_sweep_table_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(TableError, match="not a sweep table"):
        ResultTable(path)


def test_success_median_and_iqr_per_combination(tmp_path: Path) -> None:
    t = ResultTable(tmp_path / "t.csv")
    vals = [0.01, 0.02, 0.03, 0.04, 0.10]
    for i, v in enumerate(vals):
        t.append(_row(f"a{i}", 1.0, i, v < 0.05, v))
    t.append(_row("b0", 2.0, 0, True, 0.5))
    t.append({"key": "b1", "scenario": "hover", "seed": 1, "status": "error", "p.kp": 2.0})
    rows = ResultTable(t.path).rows
    gs = {g.params["p.kp"]: g for g in group(rows, ["m.quad1.rms_error_m"])}
    a, b = gs["1.0"], gs["2.0"]
    assert (a.runs, a.errors, a.passed, a.success) == (5, 0, 4, 0.8)
    s = a.stats["m.quad1.rms_error_m"]
    assert (s.median, s.q1, s.q3, s.n) == pytest.approx((0.03, 0.02, 0.04, 5))
    assert (b.runs, b.errors, b.success) == (2, 1, 0.5)
    text = report_text(rows, ["m.quad1.rms_error_m"])
    assert "kp=1.0" in text and "80%" in text and "0.03 [0.02–0.04]" in text
    assert stat([math.nan, math.inf]).n == 0
    assert pick(rows, ["quad1.*"]) == ["m.quad1.rms_error_m"]
    assert pick(rows, ["c.quad1.*"]) == ["c.quad1.rms_error_m"]
    with pytest.raises(SweepError, match="no metric matches"):
        pick(rows, ["capture_time_s"])
    assert len(filter_rows(rows, ["kp=2.0"])) == 2


def test_the_figures_are_written(tmp_path: Path) -> None:
    t = ResultTable(tmp_path / "t.csv")
    rng = np.random.default_rng(0)
    n = 0
    for kp in (1.0, 2.0, 3.0):
        for kd in (1.0, 2.0):
            for s in range(3):
                v = float(rng.uniform(0, 0.1))
                t.append(_row(f"k{n}", kp, s, v < 0.05, v, **{"p.kd": kd}))
                n += 1
    rows = ResultTable(t.path).rows
    line = plot_lines(rows, "kp", "m.quad1.rms_error_m", tmp_path / "line.png")
    heat = plot_heatmap(rows, "kp", "kd", None, tmp_path / "heat.png")
    for p in (line, heat):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    with pytest.raises(SweepError, match="no parameter 'ki'"):
        plot_lines(rows, "ki", None, tmp_path / "x.png")
