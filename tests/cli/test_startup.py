"""Both programs start fast and end quietly (issue 11).

- Building either parser (and so any ``--help``) imports none of the heavy libraries: they load
  in the commands that use them. Checked on the modules a fresh interpreter has imported, not
  on wall-clock time (which a loaded CI machine does not keep).
- ``python -m groundstation`` and ``python -m firmware_emu`` are the programs; the ground
  station starts the emulator that way.
- Output into a pipe whose reader has gone (``| head -1``) ends the program with status 141
  (as if killed by SIGPIPE) and nothing on stderr, not a BrokenPipeError traceback; a
  BrokenPipeError that is not stdout's still propagates.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

PY = sys.executable
BIN = Path(PY).parent
HEAVY = ("scipy", "matplotlib", "numba", "textual", "mcap", "pymavlink", "serial", "numpy")
CLIS = {"groundstation": "groundstation.cli.main", "firmware-emu": "firmware_emu.cli.main"}
SIGPIPE_STATUS = 141  # 128 + SIGPIPE
# The modules, not the packages' `main` functions that `import X.cli.main as m` would give
# (each `cli/__init__.py` binds `main`, the function, over the submodule's name).
gs_cli = importlib.import_module("groundstation.cli.main")
emu_cli = importlib.import_module("firmware_emu.cli.main")


def _script(name: str) -> str:
    path = BIN / name
    if not path.exists():
        pytest.skip(f"console script {name} not installed beside {PY}")
    return str(path)


def _env(unbuffered: bool = False) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    return env


def _quiet(stderr: str) -> None:
    assert "Traceback" not in stderr, stderr
    assert "BrokenPipeError" not in stderr, stderr
    assert "Exception ignored" not in stderr, stderr


# -- (a) start-up: --help runs, and building the parser imports nothing heavy ------------------
@pytest.mark.parametrize("module", CLIS.values())
def test_building_the_parser_imports_no_heavy_library(module: str) -> None:
    code = (
        f"import importlib, sys; importlib.import_module({module!r}).build_parser(); "
        "print('\\n'.join(sorted(sys.modules)))"
    )
    out = subprocess.run([PY, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = {name.split(".")[0] for name in out.split()}
    assert loaded.isdisjoint(HEAVY), sorted(loaded & set(HEAVY))


@pytest.mark.parametrize(
    "argv",
    [
        ["groundstation", "--help"],
        ["groundstation", "log", "info", "--help"],
        ["groundstation", "plot", "--help"],
        ["firmware-emu", "--help"],
        ["firmware-emu", "sim", "--help"],
        ["firmware-emu", "serve", "--help"],
        ["firmware-emu", "replay", "--help"],
    ],
    ids=" ".join,
)
def test_help_runs_as_a_process(argv: list[str]) -> None:
    p = subprocess.run([_script(argv[0]), *argv[1:]], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: "), p.stdout
    assert p.stderr == ""


def test_the_parsers_lists_are_the_real_ones() -> None:
    """The choices are spelled out in the CLIs (so --help need not import what they name)."""
    from firmware_emu.cli.choices import SCENARIO_NAMES, SERVE_SCENARIO_NAMES
    from firmware_emu.scenarios import OPEN_LOOP, scenario_names
    from groundstation.cli.choices import PLOT_KINDS
    from groundstation.figures import KINDS

    assert tuple(scenario_names()) == SCENARIO_NAMES
    assert tuple(n for n in scenario_names() if n not in OPEN_LOOP) == SERVE_SCENARIO_NAMES
    assert tuple(KINDS) == PLOT_KINDS


# -- (b) python -m -----------------------------------------------------------------------------
@pytest.mark.parametrize("package", ["groundstation", "firmware_emu"])
def test_python_dash_m_runs_the_program(package: str) -> None:
    p = subprocess.run([PY, "-m", package, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: ")
    assert p.stderr == ""  # e.g. no runpy warning about a module imported twice


def test_the_ground_station_starts_the_emulator_as_python_dash_m(tmp_path: Path) -> None:
    from groundstation.runtime.emulator import Emulator, EmulatorOptions

    cmd = Emulator(EmulatorOptions(link_dir=tmp_path / "links", mocap_port=14999)).command()
    assert cmd[:4] == [PY, "-m", "firmware_emu", "serve"]
    p = subprocess.run([*cmd, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr  # every option it passes is one serve knows
    assert p.stderr == ""


# -- (c) a closed pipe -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def long_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A log whose `log info` (a line per event) is far longer than a pipe's buffer (64 KiB),
    so the program is still writing when the reader goes."""
    from groundstation.mcaplog.writer import LogWriter

    path = tmp_path_factory.mktemp("startup") / "events.mcap"
    with LogWriter(path) as w:
        for i in range(8000):
            w.event(i * 1_000_000, f"event number {i}")
    return path


def _first_line_then_close(argv: list[str], unbuffered: bool, tmp_path: Path) -> tuple[int, str]:
    """Run argv with stdout into a pipe whose reader closes it after the first line."""
    err = tmp_path / "stderr.txt"
    with err.open("w") as ef:
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=ef, env=_env(unbuffered))
        assert proc.stdout is not None
        first = proc.stdout.readline()
        proc.stdout.close()
        status = proc.wait(timeout=60)
    assert first, "no output at all"
    return status, err.read_text()


@pytest.mark.parametrize("unbuffered", [False, True], ids=["buffered", "unbuffered"])
def test_log_info_into_head_ends_quietly(long_log: Path, unbuffered: bool, tmp_path: Path) -> None:
    argv = [_script("groundstation"), "log", "info", str(long_log)]
    status, stderr = _first_line_then_close(argv, unbuffered, tmp_path)
    _quiet(stderr)
    assert status == SIGPIPE_STATUS


@pytest.mark.parametrize("unbuffered", [False, True], ids=["buffered", "unbuffered"])
@pytest.mark.parametrize(
    "argv",
    [["firmware-emu", "list"], ["firmware-emu", "--help"], ["groundstation", "--help"]],
    ids=" ".join,
)
def test_short_output_into_head_ends_quietly(
    argv: list[str], unbuffered: bool, tmp_path: Path
) -> None:
    # Short output may all be in the pipe before the reader goes (then there is no error).
    status, stderr = _first_line_then_close([_script(argv[0]), *argv[1:]], unbuffered, tmp_path)
    _quiet(stderr)
    assert status in (0, SIGPIPE_STATUS)


@pytest.mark.parametrize("unbuffered", [False, True], ids=["buffered", "unbuffered"])
@pytest.mark.parametrize(
    "argv",
    [
        ["firmware-emu", "list"],
        ["firmware-emu", "--help"],
        ["groundstation", "--help"],
        ["groundstation", "log", "info", "LOG"],
    ],
    ids=" ".join,
)
def test_a_pipe_closed_before_any_output_ends_quietly(
    argv: list[str], unbuffered: bool, long_log: Path
) -> None:
    """Deterministic: the reader is gone before the program writes anything."""
    argv = [_script(argv[0]), *(str(long_log) if a == "LOG" else a for a in argv[1:])]
    r, w = os.pipe()
    os.close(r)
    try:
        p = subprocess.run(argv, stdout=w, stderr=subprocess.PIPE, text=True, env=_env(unbuffered))
    finally:
        os.close(w)
    _quiet(p.stderr)
    if unbuffered and argv[-1] == "--help":
        assert p.returncode == 0  # argparse's print_help itself ignores write errors
    else:
        assert p.returncode == SIGPIPE_STATUS


@pytest.mark.parametrize("cli", [gs_cli, emu_cli], ids=["groundstation", "firmware-emu"])
def test_a_broken_pipe_that_is_not_stdout_still_raises(
    cli: object, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Only stdout's reader going away is quiet: e.g. a dead subprocess's pipe is an error."""

    def broken(argv: object) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli, "_main", broken)
    with pytest.raises(BrokenPipeError):
        cli.main([])  # type: ignore[attr-defined]
