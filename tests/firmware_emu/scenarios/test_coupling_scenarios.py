"""The thesis's coupling scenarios (figs 3.9–3.11) over 50 seeds each, IMU bias and noise on,
wake on; a misaligned approach; the CLI's MCAP, CSV and PNG with the capture in them.

The 150 runs go through a pool of (at most) two processes; with the scenarios' 5 s calibration
a run is ≈ 0.8 s of CPU: measured 117 s of CPU and 108 s of wall time for the 150 on two cores
shared with other work (load average 3–4).
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest
from mcap.reader import make_reader

from firmware_emu.coupling.capture import CaptureFailure
from firmware_emu.scenarios import get_scenario
from firmware_emu.scenarios.coupling import CALIBRATION_S, with_coupling
from firmware_emu.sim.runner import SimConfig, run_scenario

pytestmark = pytest.mark.slow  # 150 coupling flights (~2.5 min of CPU)

SEEDS = range(50)
COUPLING = ("static-coupling", "intercept", "intercept-maneuver")
BIN = Path(sys.executable).parent


def _run(args: tuple[str, int]) -> tuple[int, bool, str, dict[str, float]]:
    name, seed = args
    r = run_scenario(get_scenario(name), SimConfig(seed=seed)).result
    return seed, r.passed, r.report(), r.metrics


@pytest.mark.parametrize("name", COUPLING)
def test_coupling_scenario_succeeds_over_50_seeds(name: str) -> None:
    spec = get_scenario(name)
    assert spec.imu.bias_enabled and spec.imu.noise_enabled
    assert spec.coupling is not None and spec.coupling.wake and spec.coupling.lower_active
    assert spec.calibration_s == CALIBRATION_S
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as ex:
        results = list(ex.map(_run, [(name, s) for s in SEEDS]))
    failed = [report for _, ok, report, _ in results if not ok]
    assert not failed, f"{len(failed)}/{len(results)} seeds failed:\n" + "\n".join(failed[:3])
    for _, _, _, m in results:
        assert m["captured"] == 1.0 and m["failed_attempts"] == 0.0
        assert m["miss_at_capture_mm"] < 15.1  # inside the envelope's lateral limit
        assert m["rel_speed_at_capture_m_s"] < 1.27  # under the bounce limit
        # the ground station sees it from mocap (≈0.5 s, a little more over the radio link)
        assert 0.0 < m["detection_delay_s"] < 0.75


def test_misaligned_approach_is_refused_at_contact_and_reported() -> None:
    base = get_scenario("static-coupling")
    assert base.coupling is not None
    off = dataclasses.replace(base.coupling.intercept, aim_lateral_m=(0.055, 0.0))
    run = run_scenario(with_coupling(base, intercept=off), SimConfig(seed=0))
    first = run.recording.captures[0].result
    assert not first.success and first.reason is CaptureFailure.LATERAL_MISS
    assert first.miss_m > first.envelope.lateral_max_m
    assert run.result.metrics["failed_attempts"] >= 1
    assert any(e.startswith("capture failed") for _, e in run.recording.events)
    # a later contact is a new attempt: the magnets' shear has pulled the faces true
    assert run.recording.captures[-1].result.success
    # farther off the faces never meet: no capture, and the scenario says so
    far = dataclasses.replace(base.coupling.intercept, aim_lateral_m=(0.07, 0.0))
    res = run_scenario(with_coupling(base, intercept=far), SimConfig(seed=0)).result
    assert not res.passed and res.metrics["captured"] == 0.0


def test_cli_writes_mcap_csv_png_with_the_capture(tmp_path: Path) -> None:
    out = tmp_path / "intercept.mcap"
    r = subprocess.run(
        [str(BIN / "firmware-emu"), "sim", "intercept", "--quiet", "--out", str(out)],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    assert "capture_time_s" in r.stdout and "PASS" in r.stdout
    assert out.with_suffix(".csv").stat().st_size > 10_000
    assert out.with_suffix(".png").stat().st_size > 20_000
    events, result = [], None
    with out.open("rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            if channel.topic == "/events":
                events.append(json.loads(message.data)["message"])
            elif channel.topic == "/scenario/result":
                result = json.loads(message.data)
    assert any(e.startswith("capture: chaser coupled to target") for e in events)
    assert any("coupling detected from motion capture" in e for e in events)
    assert any(e.startswith("gain schedule intercept") for e in events)
    assert result is not None and result["passed"]
    assert result["metrics"]["miss_at_capture_mm"] < 15.1
