"""The flight ELF under simavr: simulated seconds per wall second, against bare simavr.

Measured in one run, on the same ELF (the test ELF, 2 s calibration, by default):

- **bare**: `Chip.run_until` in 5 ms steps with a sample set each step, nothing else (one
  chip; two chips on two threads, as the harness runs them);
- **lockstep**: `run_scenario` with the ELF flying (`hover` for one vehicle, `two-vehicles`
  for two, chips on their own threads), the ground station, links, plant and log-free;
  the ratio to bare is what the harness costs (IMU model, plant, station, link, telemetry);
- **real time**: `firmware-emu serve --firmware ELF --vehicles 2` for a fixed time; its own
  loop report (late ticks, resyncs) and the world time it reached per wall second.

    .venv/bin/python benchmarks/hil_speed.py [--seconds 10] [--elf PATH]

The machine's load average is printed: on a shared 2-core box simavr's speed is the machine's.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

BIN = Path(sys.executable).parent
STEP_CYCLES = 80_000  # 5 ms at 16 MHz


def bare(elf: Path, seconds: float, chips: int) -> float:
    """Simulated s per wall s of ``chips`` bare chips (threads when 2), each run ``seconds``."""
    from firmware_emu.hil.chip import Chip

    cs = [Chip(elf) for _ in range(chips)]
    n = round(seconds * 200)

    def run(c: Chip) -> None:
        for k in range(1, n + 1):
            c.set_mpu_sample_si((0.0, 0.0, 9.81), (0.0, 0.0, 0.0), 30.0)
            c.run_until(k * STEP_CYCLES)

    t0 = time.perf_counter()
    if chips == 1:
        run(cs[0])
    else:
        th = [threading.Thread(target=run, args=(c,)) for c in cs]
        for x in th:
            x.start()
        for x in th:
            x.join()
    wall = time.perf_counter() - t0
    for c in cs:
        c.close()
    return seconds / wall


def lockstep(elf: Path, scenario: str, flight_s: float) -> tuple[float, float, bool]:
    """(simulated s per wall s, simulated s, passed) of a lockstep scenario flown by the ELF."""
    from firmware_emu.hil.vehicle import chip_onboard
    from firmware_emu.scenarios import get_scenario
    from firmware_emu.sim.runner import SimConfig, run_scenario

    spec = dataclasses.replace(get_scenario(scenario), calibration_s=2.0)
    ob = chip_onboard(elf, threaded=len(spec.vehicles) > 1, calibration_delay_s=2.0)
    t0 = time.perf_counter()
    run = run_scenario(spec, SimConfig(seed=0, flight_s=flight_s), onboard=ob)
    wall = time.perf_counter() - t0
    return run.sim_seconds / wall, run.sim_seconds, run.result.passed


REPORT = re.compile(r"loop period error .*")
STOPPED = re.compile(r"stopped at t = ([\d.]+) s")


def serve(elf: Path, seconds: float, vehicles: int) -> tuple[str, float]:
    """(the serve loop's own report, world seconds per wall second) over ``seconds`` of wall."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [str(BIN / "firmware-emu"), "serve", "--firmware", str(elf), "--vehicles",
               str(vehicles), "--link-dir", f"{tmp}/links", "--log", f"{tmp}/emu.mcap",
               "--duration", str(seconds)]  # fmt: skip
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert p.stdout is not None
        t_ready = t_stop = None
        lines = []
        for line in p.stdout:
            lines.append(line.rstrip())
            if line.strip() == "ready":
                t_ready = time.monotonic()
            elif t_stop is None and REPORT.search(line):  # the loop ended (the log not closed)
                t_stop = time.monotonic()
        p.wait(timeout=30)
        end = t_stop or time.monotonic()
        wall = end - (t_ready or end)
    text = "\n".join(lines)
    rep = REPORT.search(text)
    stop = STOPPED.search(text)
    world = float(stop.group(1)) if stop else float("nan")
    return (rep.group(0) if rep else text[-800:]), world / max(wall, 1e-9)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated (bare, lockstep flight)")
    ap.add_argument("--elf", type=Path, default=None, help="default: the test ELF (make)")
    ap.add_argument("--no-serve", action="store_true")
    args = ap.parse_args()
    if args.elf is None:
        from firmware_emu.hil.build import short_calibration_elf

        args.elf = short_calibration_elf()
    print(f"ELF {args.elf}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    b1 = bare(args.elf, args.seconds, 1)
    b2 = bare(args.elf, args.seconds, 2)
    print(f"bare Chip.run_until:  1 chip {b1:.3f}x real time, 2 chips (threads) {b2:.3f}x each")
    l1, s1, ok1 = lockstep(args.elf, "hover", args.seconds)
    print(f"lockstep hover (1 ELF):          {l1:.3f}x real time over {s1:.1f} s sim "
          f"= {l1 / b1:.2f} of bare (pass: {ok1})")  # fmt: skip
    l2, s2, ok2 = lockstep(args.elf, "two-vehicles", args.seconds)
    print(f"lockstep two-vehicles (2 ELFs):  {l2:.3f}x real time over {s2:.1f} s sim "
          f"= {l2 / b2:.2f} of bare 2-chip (pass: {ok2})")  # fmt: skip
    if not args.no_serve:
        rep, speed = serve(args.elf, args.seconds, 2)
        # serve paces world time to the wall clock: it keeps up when no tick resynchronised
        # and none ran over its budget; `speed` also counts the warm-up between "ready" and
        # world time 0 (a numba call and a gc, ~0.4 s), so it reads a little under 1
        print(f"serve --firmware, 2 vehicles: world {speed:.3f} s per wall s from 'ready'; {rep}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
