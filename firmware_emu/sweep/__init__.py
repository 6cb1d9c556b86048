"""Sweeps of lockstep runs on Dask distributed: a TOML spec of the scenario, seeds and axes to
vary (grid or seeded random draws), the planned runs with stable keys, the runs on a local or
remote cluster with one CSV row each (resumable), and the report (success, median and IQR per
combination, line figure or heatmap). `firmware-emu sweep SPEC`, `firmware-emu sweep report TABLE`.

Errors: `SweepError` (root), `SpecError` (with the spec's line), `TableError`.
"""

from firmware_emu.sweep.axes import AXES, Axis, axis, canonical
from firmware_emu.sweep.errors import SpecError, SweepError, TableError
from firmware_emu.sweep.executor import SweepExecutor, SweepSummary, run_sweep, todo
from firmware_emu.sweep.plan import RunTask, make_task, plan, run_key
from firmware_emu.sweep.report import GroupStats, group, plot_heatmap, plot_lines, report_text
from firmware_emu.sweep.run import execute
from firmware_emu.sweep.spec import KeyLines, SweepSpec, parse_spec
from firmware_emu.sweep.table import ResultTable
from firmware_emu.sweep.variant import build_run

__all__ = [
    "AXES",
    "Axis",
    "GroupStats",
    "KeyLines",
    "ResultTable",
    "RunTask",
    "SpecError",
    "SweepError",
    "SweepExecutor",
    "SweepSpec",
    "SweepSummary",
    "TableError",
    "axis",
    "build_run",
    "canonical",
    "execute",
    "group",
    "make_task",
    "parse_spec",
    "plan",
    "plot_heatmap",
    "plot_lines",
    "report_text",
    "run_key",
    "run_sweep",
    "todo",
]
