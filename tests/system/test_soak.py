"""The soak benchmark's 60 s version (`python -m benchmarks.soak`): two vehicles over ptys
under 5 % loss, a 1e-4 bit error rate, an outage each, two emulator restarts and a
motion-capture dropout each; every check of the full 10 minute run must hold (no crash, no
geofence excursion, every failsafe stage warranted, no corrupt frame accepted, no log gap past
its outage)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.e2e, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(400)
def test_a_minute_of_faults_loses_nothing(tmp_path: Path) -> None:
    p = subprocess.run(
        [sys.executable, "-m", "benchmarks.soak", "--duration", "60",
         "--out", str(tmp_path), "--json"],
        capture_output=True, text=True, timeout=360, cwd=ROOT,
    )  # fmt: skip
    print(p.stdout[-4000:], p.stderr[-2000:])
    r = json.loads(p.stdout.strip().splitlines()[-1])
    failed = [c for c in r["checks"] if not c["ok"]]
    assert not failed, failed
    assert p.returncode == 0
    # the faults happened: the outages and restarts took the links down, the parsers counted
    # the bit errors, and both vehicles were flown again after them
    assert r["emulator_logs"] == 3
    assert r["corrupt_counted"]["vehicle_frames_bad"] > 0
    assert all(n >= 2 for n in r["arms"].values()), r["arms"]
    assert any(s["stage"] != "NONE" for s in r["failsafe_stages"])
