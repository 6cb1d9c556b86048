"""The sweep/tune spec parsers' fuzzing findings (fuzzing/fuzz_sweep_spec.py, inputs in
tests/fuzzing/regressions/sweep_spec/): each was a traceback, a hang, a wrong line or line 0,
or a spec accepted that could not run; each is now a `SpecError` with its line and reason."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from firmware_emu.sweep.errors import SpecError
from firmware_emu.sweep.plan import plan
from firmware_emu.sweep.spec import MAX_DEPTH, MAX_RUNS, parse_spec
from firmware_emu.tune.spec import parse_tune_spec

HEAD = 'scenario = "hover"\nseeds = 2\n'
TUNE_TAIL = '[objective]\nmaximize = "success"\n'


def _refused(text: str, tune: bool = False) -> SpecError:
    with pytest.raises(SpecError) as e:
        spec = parse_tune_spec(text, "t.toml") if tune else parse_spec(text, "s.toml")
        if not tune:
            plan(spec)  # the CLI plans inside the same `except SweepError`
    return e.value


def test_a_table_array_given_to_tune_is_refused_at_its_first_header() -> None:
    e = _refused(HEAD + "[[grid]]\nkp = [1.0]\n[[grid]]\nkd = [1.0]\n", tune=True)
    assert e.line == 3 and e.reason.startswith("unknown key 'grid'")


def test_an_unknown_table_named_only_by_its_sub_table_has_the_sub_tables_line() -> None:
    e = _refused(HEAD + "[[grid]]\nkp = [1.0]\n[search.intercept.dock]\nkp = 1\n")
    assert e.line == 5 and e.reason.startswith("unknown key 'search'")
    e = _refused(HEAD + "grid = [{kpp = [1.0]}]\n")  # an array of inline tables
    assert e.line == 3 and "unknown axis 'kpp'" in e.reason


def test_an_escaped_quoted_key_is_found_at_its_line() -> None:
    e = _refused(HEAD + '[[grid]]\nkp = [1.0]\n"down\\u0077ash_ff" = [true]\n')
    assert e.line == 5 and "downwash_ff applies to" in e.reason
    e = _refused(HEAD + '"a\\"b" = 1\n')
    assert e.line == 3 and e.reason.startswith("unknown key 'a\"b'")


def test_a_line_separator_inside_a_string_does_not_shift_the_lines() -> None:
    e = _refused(HEAD + '[[grid]]\nlabel = """a\u2028b\u2029c\x85d"""\nkp = [1.0]\nkpp = [2.0]\n')
    assert e.line == 6 and "unknown axis 'kpp'" in e.reason


@pytest.mark.parametrize(
    ("value", "line"),
    [
        ("[" * 2000 + "1" + "]" * 2000, 4),  # tomllib recursed out of the interpreter's stack
        ("{a = " * 600 + "1" + "}" * 600, 4),
        ("[" * (MAX_DEPTH + 1) + "1" + "]" * (MAX_DEPTH + 1), 4),  # flatten and repr recursed
    ],
    ids=["arrays", "inline-tables", "past-max-depth"],
)
def test_nesting_past_the_limit_is_refused_at_its_line(value: str, line: int) -> None:
    e = _refused(HEAD + f"[fixed]\nkp = {value}\n")
    assert e.line == line and e.reason == f"nested deeper than {MAX_DEPTH} tables or arrays"


def test_deep_dotted_tables_are_refused_at_their_header() -> None:
    e = _refused(HEAD + "[fixed." + ".".join(["a"] * 1500) + "]\nx = 1\n")
    assert e.line == 3 and "nested deeper" in e.reason


def test_a_spec_planning_past_the_cap_is_refused_before_anything_is_allocated() -> None:
    t0 = time.monotonic()
    e = _refused('scenario = "hover"\nseeds = 9223372036854775807\n')  # was MemoryError
    assert e.line == 2 and f"<= {MAX_RUNS}" in e.reason
    big = ", ".join(str(i) for i in range(1000))
    e = _refused(HEAD + f"[[grid]]\nkp = [1.0]\n[[grid]]\nkp = [{big}]\nkd = [{big}]\n")
    assert e.line == 5 and e.reason.startswith(f"{2 + 2_000_000} runs (points × 2 seeds)")
    e = _refused(HEAD + "[[random]]\ndraws = 9223372036854775807\nkp = [1.0]\n")
    assert e.line == 3 and "a spec plans at most" in e.reason
    assert time.monotonic() - t0 < 5.0
    assert parse_spec(HEAD + "[[random]]\ndraws = 500000\n").blocks[0].draws == MAX_RUNS // 2
    e = _refused(HEAD + "[[random]]\ndraws = 500001\n")
    assert e.reason.startswith(f"{MAX_RUNS + 2} runs")


def test_a_component_of_a_one_number_firmware_field_is_refused() -> None:
    text = HEAD + "[search]\n'fw.pulse_off_us.z' = [1000.0]\n" + TUNE_TAIL  # was TypeError
    e = _refused(text, tune=True)
    assert e.line == 4 and e.reason == "fw.pulse_off_us is one number: it has no .z component"
    e = _refused(HEAD + "[[grid]]\n'fw.pulse_off_us.xy' = [1000.0]\n")  # every run raised
    assert e.line == 4 and "no .xy component" in e.reason
    spec = parse_spec(HEAD + "[[grid]]\n'fw.rate_p_us.z' = [60.0]\n")  # per-axis: still one
    assert spec.blocks[0].values["fw.rate_p_us.z"] == [60.0]


@pytest.mark.parametrize(
    ("dist", "reason"),
    [
        ("kp = {uniform = [-1.7e308, 1.7e308]}", "needs finite bounds and a finite high - low"),
        ("kp = {uniform = [-inf, 1.0]}", "needs finite bounds"),  # numpy: OverflowError
        ("'link.baud' = {integer = [0, 9223372036854775807]}", "within ±2**53"),  # ValueError
        ("kp = {integer = [9007199254740993, 9007199254740995]}", "within ±2**53"),
        ("kp = {uniform = [0, 1" + "0" * 400 + "]}", "finite high - low"),  # OverflowError
    ],
    ids=["span", "minus-inf", "int64", "float-exact", "huge-int"],
)
def test_a_random_range_numpy_cannot_draw_from_is_refused(dist: str, reason: str) -> None:
    e = _refused(HEAD + f"[[random]]\ndraws = 2\n{dist}\n")
    assert e.line == 5 and reason in e.reason, str(e)


def test_an_integer_past_floats_range_is_refused_as_a_number() -> None:
    e = _refused(HEAD + "[fixed]\nkp = 1" + "0" * 400 + "\n")  # was OverflowError
    assert e.line == 4 and e.reason.startswith("kp: needs a finite number")
    e = _refused(HEAD + "[fixed]\n\nkp = 1" + "0" * 5000 + "\n")  # tomllib's ValueError
    assert e.line == 5 and "Exceeds the limit (4300 digits)" in e.reason


@pytest.mark.parametrize(
    ("body", "line", "reason"),
    [
        ("[search]\n'kd.z' = {}\n" + TUNE_TAIL, 4, "kd.z: a random axis is one of"),
        ("[search]\n[search.kp]\n" + TUNE_TAIL, 4, "kp: a random axis is one of"),
    ],
)
def test_an_empty_table_is_refused_not_dropped(body: str, line: int, reason: str) -> None:
    e = _refused(HEAD + body, tune=True)  # was a study with no searched axis
    assert e.line == line and e.reason.startswith(reason), str(e)
    e = _refused(HEAD + "[fixed]\nkp = {}\n")  # was silently no kp at all
    assert e.line == 4 and e.reason.startswith("kp: needs a number")


def test_a_header_of_spaces_is_refused_at_once() -> None:
    t0 = time.monotonic()
    e = _refused(HEAD + "[" + " " * 3000 + "\n")  # KeyLines' regex backtracked: 24 s
    assert e.line == 3 and e.reason.startswith("not valid TOML")
    assert time.monotonic() - t0 < 1.0


@pytest.mark.parametrize("command", ["sweep", "tune"])
def test_a_spec_file_that_is_not_utf8_or_missing_is_refused_with_exit_2(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from firmware_emu.cli.main import main

    bad = tmp_path / "bad.toml"
    bad.write_bytes(b'name = "x"\nscenario = "hover"\n\xff = 1\n')
    assert main([command, str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3: not UTF-8" in err and "Traceback" not in err
    assert main([command, str(tmp_path / "missing.toml")]) == 2
    assert "cannot read it: No such file" in capsys.readouterr().err
