"""Lockstep speed: simulated seconds per wall second, with ratios against an in-run baseline.

Baseline: the plant alone (RK4 at 1 kHz, pulses held, 200 Hz calls), measured in the same
process right before the scenarios, so ratios compare like with like on whatever machine runs
this. Then the full loop (IMU → autopilot → plant at 200 Hz, station at 20 Hz, mocap noise,
recording) for each scenario: without the MCAP log, with it on the previous write path
(`LogWriter(backend="mcap")`: stdlib json and mcap's pure-Python record writer) and on the
current one (orjson and `McapRecordWriter`; same records, same values), each the best of
`--repeat` interleaved runs (a shared machine is noisy); then a profile of where the time
goes, grouped by module.

    .venv/bin/python benchmarks/lockstep_speed.py [--flight S] [--scenarios hover two-vehicles]
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import dataclasses
import functools
import pstats
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import firmware_emu.sim.log
from firmware_emu.physics.dynamics import Plant
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.scenarios import get_scenario
from firmware_emu.sim.log import SimLog
from firmware_emu.sim.runner import SimConfig, run_scenario
from groundstation.mcaplog.writer import LogWriter

LogMode = Literal["off", "old", "new"]  # no log / previous write path / current write path


def plant_only(sim_s: float) -> float:
    """Simulated seconds per wall second of the bare plant, called as the world calls it."""
    p = Plant(HORC250, Plant.hover_state(HORC250, 1.0))
    pulses = [HORC250.hover_pulse_us] * 4
    n = round(sim_s * 200)
    p.step(pulses, 0.005)  # compile / load the numba cache outside the timing
    t0 = time.perf_counter()
    for _ in range(n):
        p.step(pulses, 0.005)
    return sim_s / (time.perf_counter() - t0)


@contextlib.contextmanager
def writer_backend(mode: LogMode) -> Iterator[None]:
    """SimLog builds its LogWriter itself: for "old", hand it the previous write path."""
    if mode != "old":
        yield
        return
    saved = firmware_emu.sim.log.LogWriter
    firmware_emu.sim.log.LogWriter = functools.partial(LogWriter, backend="mcap")  # type: ignore[misc,assignment]
    try:
        yield
    finally:
        firmware_emu.sim.log.LogWriter = saved  # type: ignore[misc]


def scenario_speed(name: str, flight_s: float | None, mode: LogMode) -> tuple[float, float, int]:
    """(x real time, simulated seconds, messages logged) of one run."""
    spec = get_scenario(name)
    cfg = SimConfig(seed=1, flight_s=flight_s)
    n_msgs = 0
    with tempfile.TemporaryDirectory() as d, writer_backend(mode):
        simlog = SimLog(Path(d) / "bench.mcap") if mode != "off" else None
        t0 = time.perf_counter()
        run = run_scenario(spec, cfg, log=simlog)
        if simlog is not None:
            simlog.close()
        wall = time.perf_counter() - t0
        if simlog is not None:
            n_msgs = sum(simlog.writer._sequence.values())
    return run.sim_seconds / wall, run.sim_seconds, n_msgs


def flight_only_speed(name: str, flight_s: float) -> float:
    """Speed of the flight phase alone: a short calibration, so boot time is negligible."""
    spec = dataclasses.replace(get_scenario(name), calibration_s=0.5)
    t0 = time.perf_counter()
    run = run_scenario(spec, SimConfig(seed=1, flight_s=flight_s))
    return run.sim_seconds / (time.perf_counter() - t0)


GROUPS = {
    "dynamics.py": "plant (numba RK4)",
    "link_model.py": "XBee link model",
    "sim_link.py": "XBee link model",
    "protocol/": "protocol codecs and parsers",
    "firmware.py": "firmware comms twin",
    "world_coupling.py": "coupling (world)",
    "wake.py": "coupling (world)",
    "fleet.py": "station (HL)",
    "imu.py": "IMU model",
    "autopilot": "autopilot twin",
    "world.py": "world loop",
    "station.py": "station (HL)",
    "estimation.py": "station (HL)",
    "control/": "station (HL)",
    "sim.py": "runner",
    "scenarios/": "runner",
    "mcaplog/": "MCAP logging",
    "simlog.py": "MCAP logging",
    "mcap/": "MCAP logging",
    "json/": "MCAP logging",
    "orjson": "MCAP logging",
    "zstandard": "MCAP logging",
}


def profile(name: str, flight_s: float) -> dict[str, float]:
    spec = dataclasses.replace(get_scenario(name), calibration_s=0.5)
    prof = cProfile.Profile()
    with tempfile.TemporaryDirectory() as d:
        simlog = SimLog(Path(d) / "prof.mcap")
        prof.enable()
        run_scenario(spec, SimConfig(seed=1, flight_s=flight_s), log=simlog)
        simlog.close()
        prof.disable()
    st = pstats.Stats(prof)
    out: dict[str, float] = defaultdict(float)
    total = 0.0
    for (file, _line, _fn), (_cc, _nc, tt, _ct, _callers) in st.stats.items():  # type: ignore[attr-defined]
        total += tt
        where = file if file != "~" else _fn  # builtins: "~", named by the function
        group = next((g for k, g in GROUPS.items() if k in where), "other (numpy, builtins)")
        out[group] += tt
    return {k: v / total for k, v in sorted(out.items(), key=lambda kv: -kv[1])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--flight", type=float, default=None, help="flight seconds per scenario")
    ap.add_argument("--scenarios", nargs="+", default=["hover", "two-vehicles"])
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (best kept)")
    args = ap.parse_args()
    base = plant_only(60.0)
    print(f"baseline: plant alone (HORC250, 1 kHz RK4, 200 Hz calls): {base:8.0f}x real time")
    print()
    print(f"{'scenario':<16} {'logging':<22} {'sim s':>7} {'msgs':>7} {'x real time':>12} "
          f"{'vs plant':>9} {'vs off':>7}")  # fmt: skip
    labels = {"off": "off", "old": "on, old (json+mcap)", "new": "on, new (orjson)"}
    modes: tuple[LogMode, ...] = ("off", "old", "new")
    for name in args.scenarios:
        best: dict[LogMode, tuple[float, float, int]] = {}
        for _ in range(args.repeat):  # interleaved, so a burst of load hits every mode alike
            for mode in modes:
                r = scenario_speed(name, args.flight, mode)
                if mode not in best or r[0] > best[mode][0]:
                    best[mode] = r
        for mode in modes:
            speed, sim_s, n = best[mode]
            print(f"{name:<16} {labels[mode]:<22} {sim_s:7.1f} {n:7d} {speed:12.0f} "
                  f"{speed / base:9.3f} {speed / best['off'][0]:7.2f}")  # fmt: skip
        print(f"{name:<16} {'new / old':<22} {'':>7} {'':>7} "
              f"{best['new'][0] / best['old'][0]:11.2f}x")  # fmt: skip
        fo = flight_only_speed(name, 30.0)
        print(f"{name:<16} {'off, flight only':<22} {'':>7} {'':>7} {fo:12.0f} {fo / base:9.3f}")
    print()
    for name in args.scenarios:
        print(f"where the time goes ({name}, logging on, cProfile self time):")
        for group, frac in profile(name, 20.0).items():
            print(f"  {group:<26} {100 * frac:5.1f} %")


if __name__ == "__main__":
    main()
