"""A scenario states its expected outcome; `broadcast-latency` exists to reproduce the thesis's
instability, so reproducing it is success (exit 0), not FAIL."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from firmware_emu.scenarios import Expectation, Outcome, ScenarioResult, get_scenario
from firmware_emu.scenarios.metrics import Criterion


def _result(**values: float) -> ScenarioResult:
    crit = tuple(Criterion(k, v, 0.1) for k, v in values.items())
    return ScenarioResult("x", 0, all(c.ok for c in crit), crit, dict(values))


def test_expectation_judges_holds_and_diverges() -> None:
    holds, diverges = Expectation(), Expectation(Outcome.DIVERGES, ("a",), "why")
    ok, bad_a, bad_b = _result(a=0.0, b=0.0), _result(a=5.0, b=0.0), _result(a=0.0, b=5.0)
    assert holds.reproduced(ok) and not holds.reproduced(bad_a)
    assert diverges.reproduced(bad_a) and not diverges.reproduced(ok)
    assert not diverges.reproduced(bad_b)  # only the named criteria count as divergence
    never_flew = ScenarioResult("x", 0, False, (), {"flight_started": 0.0})
    assert not diverges.reproduced(never_flew)
    assert "REPRODUCED" in bad_a.report(diverges) and "expected: diverges" in bad_a.report(diverges)
    assert "NOT REPRODUCED" in ok.report(diverges)
    assert ok.report().startswith("scenario x (seed 0): PASS")


def test_broadcast_latency_expects_divergence_and_others_expect_to_hold() -> None:
    spec = get_scenario("broadcast-latency")
    assert spec.expect.outcome is Outcome.DIVERGES and "4.2.1" in spec.expect.why
    assert get_scenario("hover").expect.outcome is Outcome.HOLDS


@pytest.mark.slow  # one lockstep run (~4 s)
def test_cli_reports_the_reproduced_instability_and_exits_0(tmp_path: Path) -> None:
    exe = Path(sys.executable).parent / "firmware-emu"
    args = [str(exe), "sim", "broadcast-latency", "--out", str(tmp_path / "b.mcap"), "--quiet"]
    r = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "expected: diverges — REPRODUCED" in r.stdout
    assert "FAIL\n" not in r.stdout.split("\n")[2]
