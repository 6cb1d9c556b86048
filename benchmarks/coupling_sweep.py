"""Where the coupling scenarios stop succeeding: target speed, gain schedule off, lower passive.

    .venv/bin/python benchmarks/coupling_sweep.py [--seeds N] [--workers W] [--scheduler URL]

The variants are the spec `sweeps/coupling.toml` (the target at 0.2 … 3.0 m/s for `intercept`
and `intercept-maneuver`; the schedule off with the docking or the launch gains; the lower
passive; wake, downwash feed-forward and integral trim off; the chaser's yaw 45° off the
target's), built by `firmware_emu.sweep.variant`. This runs it with `firmware-emu sweep` (Dask,
resumable: runs already in logs/sweeps/coupling.csv are skipped), prints the report (success,
capture time and worst-case miss, median and IQR per variant) and draws the target-speed figure
(logs/sweeps/coupling.png: success and capture time against the target's speed, a line per
scenario and per variant that also sets the speed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from firmware_emu.cli.main import main as firmware_emu

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "sweeps" / "coupling.toml"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=None, help="seeds 0..N-1 (default the spec's 10)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--out", default=str(ROOT / "logs" / "sweeps" / "coupling.csv"))
    a = ap.parse_args()
    run = ["sweep", str(SPEC), "--out", a.out]
    for flag, v in (("--seeds", a.seeds), ("--workers", a.workers), ("--scheduler", a.scheduler)):
        if v is not None:
            run += [flag, str(v)]
    rc = firmware_emu(run)
    if rc == 2:
        return rc
    title = "coupling sweep: success and capture time against the target's speed"
    figure = str(Path(a.out).with_suffix(".png"))
    report = ["sweep", "report", a.out, "--metric", "capture_time_s", "--metric",
              "miss_at_capture_mm", "--x", "target_speed_m_s", "--figure", figure,
              "--title", title]  # fmt: skip
    return firmware_emu(report) or rc


if __name__ == "__main__":
    sys.exit(main())
