"""Flight-script inputs that atheris found to crash the parser (fuzzing/fuzz_flight_script.py);
each must now be a ScriptError that says what is wrong (tests/fuzzing/regressions/)."""

from __future__ import annotations

from pathlib import Path

import pytest

from groundstation.headless import ScriptError, load_script, parse_script


@pytest.mark.parametrize("line", ["timeout=5", "  for=1 tol=0.2  # options only", '"a=b"'])
def test_options_without_a_step_are_refused(line: str) -> None:
    # was: IndexError (args[0] of an empty tuple)
    with pytest.raises(ScriptError, match=r"line 2: options without a step"):
        parse_script(f"sleep 1\n{line}\n")


def test_a_file_that_is_not_utf8_is_refused(tmp_path: Path) -> None:
    # was: UnicodeDecodeError out of `groundstation --headless FILE` (a traceback, not a message)
    f = tmp_path / "flight.bin"
    f.write_bytes(b"sleep 1\n\xff\xfe arm *\n")
    with pytest.raises(ScriptError, match=r"not UTF-8 text \(byte 8 is 0xFF\)"):
        load_script(str(f))


def test_utf8_scripts_still_load(tmp_path: Path) -> None:
    f = tmp_path / "ok.flight"
    f.write_text("# déjà vu\nsleep 1.5\narm *\n", encoding="utf-8")
    script = load_script(str(f))
    assert [s.verb for s in script.steps] == ["sleep", "arm"]
