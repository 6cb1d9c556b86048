"""The atheris targets of the Python side (fuzzing/): each runs in a subprocess over its
regression inputs (tests/fuzzing/regressions/) and seeds (fuzzing/corpus/), then fuzzes for a
few seconds. An uncaught exception other than the module's documented error fails the test
with atheris's report.

QL_FUZZ_PY_SECONDS sets the fuzzing time per target (default 4).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import ROOT

pytest.importorskip("atheris", reason="atheris not installed (pip install atheris)")

TARGETS = ("telemetry", "flight_script", "pair_json", "sweep_spec")
SECONDS = int(os.environ.get("QL_FUZZ_PY_SECONDS", "4"))
REGRESSIONS = ROOT / "tests" / "fuzzing" / "regressions"

pytestmark = pytest.mark.slow


def _dirs(target: str) -> list[str]:
    return [
        str(d) for d in (REGRESSIONS / target, ROOT / "fuzzing" / "corpus" / target) if d.is_dir()
    ]


def _run(target: str, *args: str, timeout: float) -> str:
    r = subprocess.run(
        [sys.executable, str(ROOT / "fuzzing" / f"fuzz_{target}.py"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=ROOT,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, (
        f"fuzz_{target}.py {' '.join(args)}: exit {r.returncode}\n{out[-6000:]}"
    )
    return out


@pytest.mark.parametrize("target", TARGETS)
def test_regressions_and_seeds_pass(target: str) -> None:
    out = _run(target, "-runs=0", *_dirs(target), timeout=120)
    assert "INITED" in out, out[-2000:]


@pytest.mark.parametrize("target", TARGETS)
def test_short_fuzz_finds_nothing(target: str, tmp_path: Path) -> None:
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    out = _run(
        target,
        f"-max_total_time={SECONDS}",
        "-timeout=10",
        f"-artifact_prefix={tmp_path}/",
        str(corpus),
        *_dirs(target),
        timeout=SECONDS + 120,
    )
    assert "DONE" in out, out[-2000:]
