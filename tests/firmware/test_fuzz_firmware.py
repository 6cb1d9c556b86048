"""The libFuzzer targets of the firmware core (firmware/fuzz/): built with clang, AddressSanitizer
and UndefinedBehaviorSanitizer, run over every regression input (tests/firmware/fuzz_regressions/)
and seed (firmware/fuzz/seeds/), then fuzzed for a short while. Any crash, sanitizer report,
hang or broken invariant fails the test with the target's report.

QL_FUZZ_SECONDS sets the fuzzing time per target (default 10; .ci/run sets 30).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from firmware_emu.hil.build import make
from tests.support.paths import FIRMWARE, ROOT

TARGETS = ("v1", "v2", "command", "receive", "auth")
BUILD = FIRMWARE / "build" / "fuzz"
SEEDS = FIRMWARE / "fuzz" / "seeds"
REGRESSIONS = ROOT / "tests" / "firmware" / "fuzz_regressions"
SECONDS = int(os.environ.get("QL_FUZZ_SECONDS", "10"))

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        shutil.which("clang++") is None,
        reason="clang++ not installed (Debian: clang libclang-rt-14-dev): no libFuzzer targets",
    ),
]


@pytest.fixture(scope="module")
def binaries() -> dict[str, Path]:
    make("fuzz-build")
    return {t: BUILD / f"fuzz_{t}" for t in TARGETS}


def _run(binary: Path, *args: str, timeout: float, env: dict[str, str] | None = None) -> str:
    r = subprocess.run(
        [str(binary), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, f"{binary.name} {' '.join(args)}: exit {r.returncode}\n{out[-6000:]}"
    return out


def _dirs(target: str) -> list[str]:
    return [str(d) for d in (SEEDS / target, REGRESSIONS / target) if d.is_dir()]


@pytest.mark.parametrize("target", TARGETS)
def test_regressions_and_seeds_pass(binaries: dict[str, Path], target: str) -> None:
    """Every saved finding and seed runs clean (-runs=0: each input once, no fuzzing)."""
    files = [f for d in _dirs(target) for f in Path(d).iterdir() if f.is_file()]
    assert files, f"no seeds or regression inputs for {target}"
    out = _run(binaries[target], "-runs=0", "-timeout=10", *_dirs(target), timeout=120)
    m = re.search(r"INITED cov: (\d+)", out)
    assert m and int(m.group(1)) > 0, out[-2000:]


def test_receive_seeds_fly_and_fail_safe(binaries: dict[str, Path]) -> None:
    """The receive seeds reach what the invariants are about: calibration, arming, flight, and
    the link-loss failsafe's two stages (a corpus that never arms would fuzz the idle board)."""
    seen: set[tuple[int, int]] = set()
    for seed in sorted((SEEDS / "receive").iterdir()):
        out = _run(binaries["receive"], str(seed), timeout=60, env={"QL_FUZZ_TRACE": "1"})
        seen |= {(int(a), int(b)) for a, b in re.findall(r"mode (\d) fs (\d)", out)}
    assert {(0, 0), (1, 0), (2, 0), (2, 1), (1, 2)} <= seen, sorted(seen)


@pytest.mark.parametrize("target", TARGETS)
def test_short_fuzz_finds_nothing(binaries: dict[str, Path], target: str, tmp_path: Path) -> None:
    """SECONDS of coverage-guided fuzzing from the seeds and regression inputs: no crash,
    sanitizer report, hang or broken invariant."""
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    out = _run(
        binaries[target],
        f"-max_total_time={SECONDS}",
        "-timeout=5",
        "-print_final_stats=1",
        f"-artifact_prefix={tmp_path}/",
        str(corpus),
        *_dirs(target),
        timeout=SECONDS + 120,
    )
    inited = re.search(r"INITED cov: (\d+)", out)
    done = re.search(r"DONE\s+cov: (\d+)", out)
    assert inited and done, out[-2000:]
    assert int(done.group(1)) >= int(inited.group(1)), out[-2000:]
    assert not list(tmp_path.glob("crash-*")) and not list(tmp_path.glob("timeout-*"))
