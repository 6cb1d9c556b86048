"""The gain search: specs checked (line and reason), the objective lexicographic by
construction, and a tiny study on a local Dask cluster whose best is no worse than the defaults'
objective recomputed from fresh runs, and which resumes without enqueuing the defaults again."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from firmware_emu.sweep.errors import SpecError
from firmware_emu.sweep.executor import SweepExecutor
from firmware_emu.sweep.run import execute
from firmware_emu.sweep.table import ResultTable
from firmware_emu.tune.objective import Objective, value
from firmware_emu.tune.spec import parse_tune_spec
from firmware_emu.tune.study import describe_best, open_study, trial_tasks, tune

SPEC = """\
name = "hover-kp"
scenario = "hover"
seeds = 3
trials = 4
sampler_seed = 1
[fixed]
calibration_s = 1.0
duration_s = 9.0
[search]
kp = {uniform = [1.0, 4.0]}
[objective]
maximize = "success"
then_minimize = "quad1.rms_error_m"
scale = 0.05
"""


def _refused(text: str) -> SpecError:
    with pytest.raises(SpecError) as e:
        parse_tune_spec(textwrap.dedent(text), "t.toml")
    return e.value


def test_the_spec_knows_the_defaults_and_refuses_what_cannot_hold_them() -> None:
    spec = parse_tune_spec(SPEC)
    assert spec.defaults == {"kp": 2.0} and spec.seeds == (0, 1, 2) and spec.trials == 4
    assert spec.objective == Objective("success", True, "m.quad1.rms_error_m", False, 0.05)
    e = _refused(SPEC.replace("[1.0, 4.0]", "[2.5, 4.0]"))
    assert e.line == 10 and "default 2.0 is outside the search space" in e.reason
    e = _refused(SPEC.replace("kp = {", "kd = {"))
    assert e.line == 10 and "search kd.xy and kd.z instead" in e.reason
    spec = parse_tune_spec(SPEC.replace("kp = {uniform = [1.0, 4.0]}", "kd.z = {uniform = [1, 4]}"))
    assert spec.defaults == {"kd.z": 2.4}
    e = _refused(SPEC.replace('maximize = "success"', 'minimize = "quad1.max_error_m"'))
    assert e.line == 13 and "a second objective needs maximize" in e.reason
    e = _refused(SPEC.replace("scale = 0.05", "scale = -1"))
    assert e.line == 14 and "scale needs a number > 0" in e.reason
    e = _refused(SPEC.replace("[search]", "[serach]"))
    assert e.line == 9 and "unknown key 'serach'" in e.reason


def test_one_more_passing_seed_always_wins_whatever_the_second_metric() -> None:
    obj = Objective("success", True, "m.t", False, 2.0)
    rng = np.random.default_rng(0)
    n = 5
    for _ in range(300):
        k = int(rng.integers(0, n))
        worse = [
            {"status": "ok", "passed": i < k, "m.t": float(rng.uniform(0, 1e6))} for i in range(n)
        ]
        better = [
            {"status": "ok", "passed": i <= k, "m.t": float(rng.uniform(0, 1e6))} for i in range(n)
        ]
        assert value(obj, better) < value(obj, worse)
    fast = [{"status": "ok", "passed": True, "m.t": 1.0}] * n
    slow = [{"status": "ok", "passed": True, "m.t": 2.0}] * n
    assert value(obj, fast) < value(obj, slow) < 1.0 / (n + 1)
    assert value(obj, [{"status": "error"}] * n) == pytest.approx(1.0 + 1.0 / (n + 1))
    lone = Objective("m.t", False)
    assert value(lone, [{"status": "ok", "m.t": "3.0"}, {"status": "ok", "m.t": "nan"}]) == 3.0


# The study's budget: 3 trials × 2 seeds of a 3 s hover (~1 s each on the workers).
SMALL = SPEC.replace("seeds = 3", "seeds = 2").replace("trials = 4", "trials = 3")
SMALL = SMALL.replace("duration_s = 9.0", "duration_s = 3.0").replace(
    'maximize = "success"\nthen_minimize = "quad1.rms_error_m"\nscale = 0.05',
    'minimize = "quad1.peak_tilt_deg"',
)


@pytest.mark.slow
def test_a_tiny_study_is_no_worse_than_the_defaults_and_resumes(tmp_path: Path) -> None:
    spec = parse_tune_spec(SMALL, "hover-kp.toml")
    assert spec.objective == Objective("m.quad1.peak_tilt_deg", False)
    table = ResultTable(tmp_path / "hover-kp.csv")
    storage = tmp_path / "hover-kp.optuna.sqlite3"
    with SweepExecutor(workers=2) as ex:
        result = tune(spec, table, ex, storage, progress=False)
        assert result.trials == 3
        assert result.default is not None and result.default.number == 0
        assert result.default.params == {"kp": 2.0}
        # the defaults' objective recomputed from fresh runs, in this process
        fresh = [execute(t) for t in trial_tasks(spec, spec.defaults)]
        assert all(r["status"] == "ok" for r in fresh)
        j_default = value(spec.objective, fresh)
        assert result.default.value == j_default
        assert result.best.value <= j_default
        assert [int(r["seed"]) for r in result.best.rows] == [0, 1]
        assert value(spec.objective, result.best.rows) == result.best.value
        text = describe_best(result)
        assert f"best     (trial {result.best.number})" in text and "kp = " in text
        # resumed: one more trial, the defaults are not enqueued twice, no run is flown twice
        more = tune(spec, table, ex, storage, trials=1, progress=False)
    assert more.trials == 4
    study = open_study(spec, storage)
    assert sum(bool(t.user_attrs.get("default")) for t in study.trials) == 1
    keys = [r["key"] for r in ResultTable(table.path).rows]
    assert len(keys) == len(set(keys)) and len(keys) <= 4 * 2
    assert math.isfinite(more.best.value) and more.best.value <= result.best.value


def test_the_intercept_tune_spec_in_the_repository_starts_from_the_schedules_gains() -> None:
    path = Path(__file__).resolve().parents[3] / "sweeps" / "intercept_tune.toml"
    spec = parse_tune_spec(path.read_text(), str(path))
    assert spec.defaults == {
        "intercept.pursuit.kp.xy": 2.0,
        "intercept.pursuit.kd.xy": 1.7,
        "intercept.dock.kp.xy": 4.0,
    }
    assert spec.fixed == {"target_speed_m_s": 1.5} and len(spec.seeds) == 20
    assert spec.objective == Objective("success", True, "m.capture_time_s", False, 10.0)
