"""Where the coupling scenarios stop succeeding: target speed, gain schedule off, lower passive.

    .venv/bin/python benchmarks/coupling_sweep.py [--seeds N] [--workers W] [--quick]

Each row runs one variant of a scenario over N seeds (IMU bias and noise on, wake on unless the
row says otherwise) and prints the success rate, the capture time (median and worst), the
worst miss at capture, and which criteria failed how often. The variants:

* target speed: `intercept` / `intercept-maneuver` with the target at 0.2 … 1.6 m/s;
* gain schedule off: one fixed set of gains throughout, either the docking gains
  ("aggressive") or the launch gains ("low"), at 0.4 and 0.8 m/s;
* lower passive: the lower's motors off once coupled (dead weight on the upper's 4 rotors);
* and, for context: wake off, the ground station's downwash feed-forward off, integral trim
  off, and the chaser's yaw offset by 45° from the target's (rotors between the wakes).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from firmware_emu.scenarios import get_scenario
from firmware_emu.scenarios.base import ScenarioSpec
from firmware_emu.scenarios.coupling import intercept, with_coupling
from groundstation.control.schedule import GainSchedule
from groundstation.scenarios.catalogue import DOCK, LAUNCH

Variant = tuple[str, Callable[[], ScenarioSpec]]


def _intercept(v: float, turn: bool = False, **changes: object) -> Callable[[], ScenarioSpec]:
    def make() -> ScenarioSpec:
        spec = intercept(turn=turn, speed_m_s=v)
        return with_coupling(spec, **changes) if changes else spec

    return make


def _named(name: str, **changes: object) -> Callable[[], ScenarioSpec]:
    def make() -> ScenarioSpec:
        spec = get_scenario(name)
        return with_coupling(spec, **changes) if changes else spec

    return make


def _yaw45(name: str) -> Callable[[], ScenarioSpec]:
    def make() -> ScenarioSpec:
        spec = get_scenario(name)
        assert spec.coupling is not None
        ip = dataclasses.replace(spec.coupling.intercept, yaw_offset_rad=math.pi / 4)
        return with_coupling(spec, intercept=ip)

    return make


def _calibrated(name: str, calibration_s: float) -> Callable[[], ScenarioSpec]:
    def make() -> ScenarioSpec:
        spec = dataclasses.replace(get_scenario(name), calibration_s=calibration_s)
        return with_coupling(spec, trim=None)

    return make


AGGRESSIVE = GainSchedule.fixed("off-aggressive", DOCK)
LOW = GainSchedule.fixed("off-low", LAUNCH)


def variants(quick: bool) -> list[Variant]:
    speeds = (0.4, 0.8, 1.2) if quick else (0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.6, 2.0, 2.5, 3.0)
    rows: list[Variant] = [(f"intercept v={v}", _intercept(v)) for v in speeds]
    rows += [(f"intercept-maneuver v={v}", _intercept(v, turn=True)) for v in speeds]
    for v in (0.4, 0.8):
        rows += [
            (f"intercept v={v} schedule off (aggressive)", _intercept(v, schedule=AGGRESSIVE)),
            (f"intercept v={v} schedule off (low)", _intercept(v, schedule=LOW)),
        ]
    rows += [
        ("intercept-maneuver schedule off (aggressive)", _named("intercept-maneuver",
                                                                schedule=AGGRESSIVE)),
        ("static-coupling schedule off (aggressive)", _named("static-coupling",
                                                             schedule=AGGRESSIVE)),
        ("static-coupling lower passive", _named("static-coupling", lower_active=False)),
        ("intercept lower passive", _named("intercept", lower_active=False)),
        ("intercept v=0.8 lower passive", _intercept(0.8, lower_active=False)),
        ("intercept-maneuver lower passive", _named("intercept-maneuver", lower_active=False)),
        ("static-coupling wake off", _named("static-coupling", wake=False)),
        ("static-coupling downwash feed-forward off", _named("static-coupling",
                                                             downwash_ff=False)),
        ("intercept downwash feed-forward off", _named("intercept", downwash_ff=False)),
        ("static-coupling trim off", _named("static-coupling", trim=None)),
        ("intercept trim off", _named("intercept", trim=None)),
        ("static-coupling trim off, 40 s calibration", _calibrated("static-coupling", 40.0)),
        ("static-coupling yaw offset 45°", _yaw45("static-coupling")),
        ("intercept yaw offset 45°", _yaw45("intercept")),
    ]  # fmt: skip
    return rows


def _one(args: tuple[int, int, bool]) -> tuple[int, bool, list[str], float, float]:
    from firmware_emu.sim.runner import SimConfig, run_scenario

    row, seed, quick = args
    spec = variants(quick)[row][1]()
    r = run_scenario(spec, SimConfig(seed=seed)).result
    m = r.metrics
    bad = [c.name for c in r.criteria if not c.ok]
    return row, r.passed, bad, m.get("capture_time_s", math.nan), m.get("miss_at_capture_mm",
                                                                          math.nan)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--quick", action="store_true", help="fewer speeds")
    ap.add_argument("--only", default="", help="rows whose label contains this")
    a = ap.parse_args()
    rows = variants(a.quick)
    keep = [i for i, (label, _) in enumerate(rows) if a.only in label]
    jobs = [(i, s, a.quick) for i in keep for s in range(a.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=a.workers) as ex:
        results = list(ex.map(_one, jobs, chunksize=2))
    wall = time.perf_counter() - t0
    print(f"{len(jobs)} runs, {a.seeds} seeds per row, {a.workers} workers, {wall:.0f} s wall\n")
    print(f"{'variant':<46} {'ok':>6} {'capture s med/max':>18} {'miss mm max':>11}  failures")
    for i, (label, _) in enumerate(rows):
        rs = [r for r in results if r[0] == i]
        if not rs:
            continue
        ok = sum(r[1] for r in rs)
        cap = np.array([r[3] for r in rs], dtype=float)
        miss = np.array([r[4] for r in rs], dtype=float)
        fails = Counter(c for r in rs for c in r[2])
        cap_s = f"{np.nanmedian(cap):.1f}/{np.nanmax(cap):.1f}" if np.isfinite(cap).any() else "-"
        miss_s = f"{np.nanmax(miss):.1f}" if np.isfinite(miss).any() else "-"
        why = ", ".join(f"{k} ×{n}" for k, n in fails.most_common(3))
        print(f"{label:<46} {ok:>3}/{len(rs):<2} {cap_s:>18} {miss_s:>11}  {why}")


if __name__ == "__main__":
    main()
