"""Lockstep speed: simulated seconds per wall second, against baselines timed in the same run.

Baselines, each measured in this process right before quadlink's runs (ratios then compare
like with like on whatever machine, under whatever load, runs this):

- the bare plant (RK4 at 1 kHz, pulses held, called at 200 Hz as the world calls it);
- RotorPy's hover (PyPI ``rotorpy``): ``Environment(Multirotor(crazyflie quad_params),
  SE3Control(quad_params), HoverTraj())`` at its default 100 Hz ``sim_rate`` (solve_ivp RK45
  per step, its default IMU and motion capture, no wind), ``run(t_final, plot=False,
  animate_bool=False, verbose=False)``; timed from ``run`` to its return (not the imports).

quadlink (issue 14's targets, each the best of ``--repeat`` interleaved runs, seed 3):

- ``hover`` in the loop (``run_scenario`` to the log's close) with the full MCAP log,
  ``fw/trace`` included, ``--flight`` 60 s (101.6 s simulated with the 40 s calibration):
  ≥ 150× real time, and ≥ 50× RotorPy's hover;
- ``intercept`` in the loop with the full log, its own duration: ≥ 80×;
- the whole process of ``firmware-emu sim hover --duration 60`` with its default outputs
  (MCAP, CSV, PNG; imports and start-up included): ≥ 50×.

Then, with ``--profile``, where the time of the hover goes (cProfile self time by part) and the
top functions.

    .venv/bin/python benchmarks/lockstep_speed.py [--repeat 3] [--rotorpy-s 10] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import re
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from firmware_emu.physics.dynamics import Plant
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.scenarios import get_scenario
from firmware_emu.sim.log import SimLog
from firmware_emu.sim.runner import SimConfig, run_scenario

SEED = 3
TARGETS = {"hover": 150.0, "intercept": 80.0, "process": 50.0, "vs_rotorpy": 50.0}


def plant_only(sim_s: float) -> float:
    """Simulated seconds per wall second of the bare plant, called as the world calls it."""
    p = Plant(HORC250, Plant.hover_state(HORC250, 1.0))
    pulses = (HORC250.hover_pulse_us,) * 4
    n = round(sim_s * 200)
    p.step(pulses, 0.005)  # compile / load the numba cache outside the timing
    t0 = time.perf_counter()
    for _ in range(n):
        p.step(pulses, 0.005)
    return sim_s / (time.perf_counter() - t0)


def rotorpy_hover(sim_s: float) -> tuple[float, str] | None:
    """(× real time, version) of RotorPy's default hover; None if rotorpy is not installed."""
    try:
        from importlib.metadata import version

        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.hover_traj import HoverTraj
        from rotorpy.vehicles.crazyflie_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        return None
    env = Environment(
        vehicle=Multirotor(quad_params),
        controller=SE3Control(quad_params),
        trajectory=HoverTraj(),
    )
    t0 = time.perf_counter()
    out = env.run(t_final=sim_s, plot=False, animate_bool=False, verbose=False)
    wall = time.perf_counter() - t0
    simulated = float(out["time"][-1])
    return simulated / wall, version("rotorpy")


def in_loop(name: str, flight_s: float | None) -> tuple[float, float, int]:
    """(× real time, simulated seconds, messages) of one run with the full MCAP log, from
    `run_scenario` to the log's close."""
    spec = get_scenario(name)
    with tempfile.TemporaryDirectory() as d:
        log = SimLog(Path(d) / "bench.mcap")  # fw_trace on: the default
        t0 = time.perf_counter()
        run = run_scenario(spec, SimConfig(seed=SEED, flight_s=flight_s), log=log)
        log.close()
        wall = time.perf_counter() - t0
        n = sum(log.writer._sequence.values())
    return run.sim_seconds / wall, run.sim_seconds, n


def whole_process(duration_s: float) -> tuple[float, float]:
    """(× real time, wall seconds) of ``firmware-emu sim hover --duration S`` as a new process
    writing its default outputs (MCAP, CSV, PNG) into a temporary directory."""
    with tempfile.TemporaryDirectory() as d:
        out = str(Path(d) / "h.mcap")
        cmd = [sys.executable, "-m", "firmware_emu", "sim", "hover", "--seed", str(SEED),
               "--duration", str(duration_s), "--quiet", "--out", out]  # fmt: skip
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        if p.returncode != 0 or not (Path(d) / "h.png").is_file():
            raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
        m = re.search(r"simulated ([0-9.]+) s", p.stdout)
        assert m is not None, p.stdout
    return float(m.group(1)) / wall, wall


GROUPS = {  # path fragment → part of the loop (first match wins)
    "firmware_emu/physics/dynamics": "plant (numba RK4)",
    "firmware_emu/physics/kernels": "plant (numba RK4)",
    "firmware_emu/physics/imu": "IMU model",
    "firmware_emu/autopilot/comms": "firmware comms twin",
    "firmware_emu/autopilot/": "autopilot twin",
    "firmware_emu/link/": "XBee link model",
    "firmware_emu/sim/link": "XBee link model",
    "groundstation/protocol/": "protocol codecs and parsers",
    "firmware_emu/coupling/": "coupling (world)",
    "firmware_emu/sim/world": "world loop",
    "firmware_emu/sim/onboard": "world loop",
    "groundstation/station/": "station (HL)",
    "groundstation/control/": "station (HL)",
    "firmware_emu/sim/runner": "runner",
    "firmware_emu/scenarios/": "runner",
    "firmware_emu/sim/log": "MCAP logging",
    "firmware_emu/sim/trace": "MCAP logging",
    "groundstation/mcaplog/": "MCAP logging",
    "orjson": "MCAP logging",
    "zstandard": "MCAP logging",
}


def profile(name: str, flight_s: float | None, top: int) -> None:
    prof = cProfile.Profile()
    with tempfile.TemporaryDirectory() as d:
        log = SimLog(Path(d) / "prof.mcap")
        prof.enable()
        run_scenario(get_scenario(name), SimConfig(seed=SEED, flight_s=flight_s), log=log)
        log.close()
        prof.disable()
    st = pstats.Stats(prof)
    groups: dict[str, float] = defaultdict(float)
    total = 0.0
    rows = []
    for (file, line, fn), (_cc, nc, tt, ct, _callers) in st.stats.items():  # type: ignore[attr-defined]
        total += tt
        where = file if file != "~" else fn  # builtins: "~", named by the function
        groups[next((g for k, g in GROUPS.items() if k in where), "other (numpy, builtins)")] += tt
        rows.append((tt, nc, ct, f"{'/'.join(Path(file).parts[-2:])}:{line}({fn})"))
    print(f"where the time goes ({name}, full log, cProfile self time, {total:.2f} s profiled):")
    for g, tt in sorted(groups.items(), key=lambda kv: -kv[1]):
        print(f"  {g:<28} {100 * tt / total:5.1f} %")
    print(f"top {top} functions by self time:  self [s]   calls   cumulative [s]")
    for tt, nc, ct, label in sorted(rows, reverse=True)[:top]:
        print(f"  {label:<60} {tt:7.3f} {nc:8d} {ct:8.3f}")


def verdict(value: float, target: float) -> str:
    return f"{'PASS' if value >= target else 'FAIL'} (target >= {target:g}x)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (best kept)")
    ap.add_argument("--flight", type=float, default=60.0, help="hover flight seconds")
    ap.add_argument("--rotorpy-s", type=float, default=10.0, help="RotorPy hover seconds")
    ap.add_argument("--profile", action="store_true", help="profile the hover afterwards")
    ap.add_argument("--top", type=int, default=15, help="functions listed by --profile")
    args = ap.parse_args()
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} CPUs")
    base = plant_only(60.0)
    print(f"baseline: plant alone (HORC250, 1 kHz RK4, 200 Hz calls): {base:8.0f}x real time")
    rp = rotorpy_hover(2.0)  # a first short run: imports, caches
    if rp is not None:
        rp = max((rotorpy_hover(args.rotorpy_s) for _ in range(args.repeat)), key=lambda r: r[0])  # type: ignore[arg-type,return-value]
        print(f"baseline: RotorPy {rp[1]} hover (crazyflie, SE3Control, HoverTraj, 100 Hz, "
              f"{args.rotorpy_s:g} s): {rp[0]:8.2f}x real time")  # fmt: skip
    else:
        print("baseline: RotorPy not installed (pip install rotorpy); no ratio against it")
    in_loop("hover", 1.0)  # warm caches outside the timing
    best: dict[str, tuple[float, float, int]] = {}
    proc: tuple[float, float] | None = None
    for _ in range(args.repeat):  # interleaved, so a burst of load hits every run alike
        for name, flight in (("hover", args.flight), ("intercept", None)):
            r = in_loop(name, flight)
            if name not in best or r[0] > best[name][0]:
                best[name] = r
        p = whole_process(args.flight)
        if proc is None or p[0] > proc[0]:
            proc = p
    assert proc is not None
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print()
    print(f"{'run':<44} {'sim s':>7} {'msgs':>7} {'x real time':>12} {'vs plant':>9}  verdict")
    for name in ("hover", "intercept"):
        speed, sim_s, n = best[name]
        label = f"{name} in the loop, full MCAP log (fw/trace on)"
        print(f"{label:<44} {sim_s:7.1f} {n:7d} {speed:12.1f} {speed / base:9.3f}  "
              f"{verdict(speed, TARGETS[name])}")  # fmt: skip
    label = f"process: firmware-emu sim hover --duration {args.flight:g}"
    v = verdict(proc[0], TARGETS["process"])
    print(f"{label:<44} {'':>7} {'':>7} {proc[0]:12.1f} {'':>9}  {v}  ({proc[1]:.2f} s wall)")
    if rp is not None:
        ratio = best["hover"][0] / rp[0]
        print(f"{'hover in the loop / RotorPy hover':<44} {'':>7} {'':>7} {ratio:12.1f} {'':>9}  "
              f"{verdict(ratio, TARGETS['vs_rotorpy'])}")  # fmt: skip
    if args.profile:
        print()
        profile("hover", args.flight, args.top)


if __name__ == "__main__":
    main()
