"""Sweep specs: bad ones are refused with the line and the reason before anything starts; good
ones give the planned runs (grids, seeded random draws) with stable keys."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from firmware_emu.scenarios import OPEN_LOOP, scenario_names
from firmware_emu.sweep.axes import CLOSED_LOOP
from firmware_emu.sweep.errors import SpecError
from firmware_emu.sweep.plan import plan, run_key
from firmware_emu.sweep.spec import parse_spec

HEAD = 'scenario = "hover"\nseeds = 2\n'


def _refused(text: str) -> SpecError:
    with pytest.raises(SpecError) as e:
        parse_spec(textwrap.dedent(text), "s.toml")
    return e.value


@pytest.mark.parametrize(
    ("body", "line", "reason"),
    [
        ("[[grid]]\nkpp = [1.0, 2.0]\n", 4, "unknown axis 'kpp'; did you mean kp"),
        ('[[grid]]\nkp = [1.0, "two"]\n', 4, "kp: needs a number, got 'two'"),
        ("[[grid]]\nkp = [1.0]\n[[grid]]\nkd = []\n", 6, "kd: an empty list gives no runs"),
        ("[[grid]]\ntarget_speed_m_s = [1.0]\n", 4, "applies to intercept, intercept-maneuver"),
        ("[[grid]]\nkp = [[1.0, 2.0]]\n", 4, "needs one number or three (x, y, z), got 2"),
        ('[[grid]]\n"fw.rate_q_us" = [1.0]\n', 4, "unknown axis 'fw.rate_q_us'"),
        ('[[grid]]\nschedule = ["on"]\n', 4, "schedule applies to static-coupling"),
        ("[[random]]\nkp = {uniform = [1.0, 3.0]}\n", 3, "needs draws = N >= 1, got None"),
        ("[[random]]\ndraws = 3\nkp = {uniform = [3.0, 1.0]}\n", 5, "needs low < high"),
        ("[[random]]\ndraws = 3\nkp = {normal = [1.0, 3.0]}\n", 5, "a random axis is one of"),
        ("[[grid]]\nkp = {uniform = [1.0, 3.0]}\n", 4, "a grid axis is a list of values"),
        ('[fixed]\nhl_rate_hz = "fast"\n', 4, "hl_rate_hz: needs a number"),
        ('colour = "red"\n', 3, "unknown key 'colour'"),
        ("[[grid]]\nwake = [true]\n", 4, "wake applies to static-coupling"),
        ("[[grid]]\nkp = [1.0,\n", 4, "not valid TOML"),
        ('[grid]\nkp = [1.0]\nkd = ["x"]\n', 5, "kd: needs a number"),  # one [grid] table
        ("[[grid]]\nkp = [1.0]\ndraws = 3\n", 5, "draws/seed belong in a [[random]] block"),
    ],
    ids=lambda x: x if isinstance(x, str) and len(x) < 40 else None,
)
def test_a_bad_spec_is_refused_with_its_line_and_reason(body: str, line: int, reason: str) -> None:
    e = _refused(HEAD + body)
    assert e.line == line, str(e)
    assert reason in e.reason, str(e)
    assert str(e).startswith(f"s.toml:{line}: ")


def test_unknown_scenario_and_bad_seeds_are_refused_at_their_line() -> None:
    e = _refused('seeds = 2\nscenario = "hoover"\n')
    assert e.line == 2 and e.reason.startswith("unknown scenario 'hoover'")
    e = _refused('scenario = "hover"\n\nseeds = 0\n')
    assert e.line == 3 and "N >= 1" in e.reason
    e = _refused('scenario = "luukkonen2011"\nseeds = 1\n')
    assert e.line == 1 and "closed-loop" in e.reason


def test_a_key_inside_a_sub_table_reports_its_own_line() -> None:
    e = _refused(HEAD + "[[grid]]\nkp = [1.0]\n[grid.fw]\nrate_p_us = [[1, 2]]\nangle_q = [1]\n")
    assert e.line == 7 and "fw.angle_q" in e.reason


def test_a_refused_spec_starts_nothing(tmp_path: Path) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(HEAD + "[[grid]]\nkp = [1.0, 2.0]\nhl_rate = [20.0]\n")
    out = tmp_path / "t.csv"
    code = (
        "import sys; from firmware_emu.cli.main import main; "
        f"rc = main(['sweep', {str(spec)!r}, '--out', {str(out)!r}]); "
        "print(rc, 'distributed' in sys.modules, 'optuna' in sys.modules)"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.stdout.split() == ["2", "False", "False"], p.stdout + p.stderr
    assert f"{spec}:5: hl_rate: unknown axis 'hl_rate'; did you mean hl_rate_hz" in p.stderr
    assert not out.exists()


def test_the_axes_know_every_closed_loop_scenario() -> None:
    assert list(CLOSED_LOOP) == [n for n in scenario_names() if n not in OPEN_LOOP]


def test_a_grid_is_every_combination_times_the_seeds_and_blocks_union() -> None:
    spec = parse_spec(
        HEAD + "[fixed]\ncalibration_s = 1\n[[grid]]\nkp = [1, 2, 3]\nkd = [[1, 1, 2], 2]\n"
        "[[grid]]\nkp = [2]\nkd = [2.0]\n"  # the same runs as one combination above: kept once
    )
    tasks = plan(spec)
    assert len(tasks) == 3 * 2 * 2
    assert {t.seed for t in tasks} == {0, 1}
    assert all(t.params["calibration_s"] == 1.0 for t in tasks)
    assert {(t.params["kp"], str(t.params["kd"])) for t in tasks} == {
        (kp, kd) for kp in (1.0, 2.0, 3.0) for kd in ("[1.0, 1.0, 2.0]", "2.0")
    }
    assert len({t.key for t in tasks}) == len(tasks)


def test_the_key_is_stable_across_order_and_number_spelling() -> None:
    a = run_key("hover", {"kp": 2.0, "kd": [1.0, 1.0, 2.0]}, 3)
    b = plan(parse_spec('seeds = [3]\nscenario = "hover"\n[[grid]]\nkd = [[1, 1, 2]]\nkp = [2]\n'))
    assert [t.key for t in b] == [a]
    assert a != run_key("hover", {"kp": 2.0, "kd": [1.0, 1.0, 2.0]}, 4)
    assert a != run_key("push", {"kp": 2.0, "kd": [1.0, 1.0, 2.0]}, 3)


def test_random_draws_are_seeded_and_inside_their_ranges() -> None:
    text = HEAD + (
        "[[random]]\ndraws = 20\nseed = {seed}\nkp = {{uniform = [1.0, 3.0]}}\n"
        "hl_rate_hz = [10.0, 20.0, 40.0]\n'fw.calibration_window_s' = {{log_uniform = [0.5, 2]}}\n"
    )
    a, b = plan(parse_spec(text.format(seed=1))), plan(parse_spec(text.format(seed=1)))
    c = plan(parse_spec(text.format(seed=2)))
    assert [t.key for t in a] == [t.key for t in b]
    assert {t.key for t in a}.isdisjoint(t.key for t in c)
    assert len(a) == 40
    kp = [t.params["kp"] for t in a]
    assert all(1.0 <= v <= 3.0 for v in kp) and len(set(kp)) == 20
    assert {t.params["hl_rate_hz"] for t in a} == {10.0, 20.0, 40.0}
    assert all(0.5 <= t.params["fw.calibration_window_s"] <= 2.0 for t in a)


def test_the_coupling_spec_in_the_repository_plans_the_old_benchmarks_rows() -> None:
    path = Path(__file__).resolve().parents[3] / "sweeps" / "coupling.toml"
    spec = parse_spec(path.read_text(), str(path))
    tasks = plan(spec)
    points = {(t.scenario, tuple(sorted(t.params.items()))) for t in tasks}
    assert len(points) == 38 and len(tasks) == 380
    assert ("intercept-maneuver", (("target_speed_m_s", 3.0),)) in points
    assert ("static-coupling", (("calibration_s", 40.0), ("trim", False))) in points


def test_every_sweep_spec_in_the_repository_is_valid() -> None:
    folder = Path(__file__).resolve().parents[3] / "sweeps"
    specs = [p for p in sorted(folder.glob("*.toml")) if "[search]" not in p.read_text()]
    assert len(specs) >= 2
    for p in specs:
        assert plan(parse_spec(p.read_text(), str(p))), p
