"""The emulator's real-time 200 Hz loop: period error p50/p99 and CPU, for 1 and 2 vehicles.

Starts `firmware-emu serve` as a subprocess on ptys, streams v2 set points at 20 Hz to every
vehicle (and reads the telemetry back) for a fixed time, stops it with SIGTERM and reads the
period statistics it prints and its CPU time (rusage from wait4). The baseline is an idle
200 Hz sleep loop in this process measured the same way, so the ratios show what the
emulator's work adds to the scheduler's own jitter on this machine.

    .venv/bin/python benchmarks/serve_loop.py [--seconds 10] [--emu "CMD"]

``--emu`` runs another build of the emulator (e.g. ``"env PYTHONPATH=/tmp/old
.venv/bin/python -m firmware_emu"``) for before/after comparisons on the same machine
load. The emulator's own report also says why its late ticks were late (work over budget or
a late wake-up); it is printed as is. The machine's load average is printed too: on a busy
2-core machine the scheduler's wake-up latency, not the emulator, sets the p99. ``--fifo``
runs the emulator (``chrt -f 10``) and the baseline under SCHED_FIFO, where privileges allow,
so the numbers show the emulator's own jitter with other processes out of the way.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from groundstation.protocol import v2
from groundstation.protocol.messages import Setpoint

BIN = Path(sys.executable).parent
PERIOD_RE = re.compile(r"p50 ([\d.]+) ms, p99 ([\d.]+) ms(?:, max ([\d.]+) ms)?")
EMU = [str(BIN / "firmware-emu")]


def baseline(seconds: float, dt: float = 0.005) -> tuple[float, float]:
    """Period error of a bare sleep-to-deadline loop at 200 Hz in this process [ms]."""
    ticks = []
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < seconds:
        k += 1
        due = t0 + k * dt
        now = time.monotonic()
        if now < due:
            time.sleep(due - now)
        ticks.append(time.monotonic())
    err = np.abs(np.diff(ticks) - dt) * 1e3
    return float(np.percentile(err, 50)), float(np.percentile(err, 99))


def run(
    vehicles: int, seconds: float, emu: list[str] = EMU
) -> tuple[float, float, float, float, str]:
    """(p50 ms, p99 ms, max ms, CPU fraction of one core, the emulator's loop report) of the
    emulator under a 20 Hz stream."""
    import serial

    with tempfile.TemporaryDirectory() as d:
        proc = subprocess.Popen(
            [*emu, "serve", "--vehicles", str(vehicles),
             "--calibration-s", "1", "--log", f"{d}/b.mcap", "--link-dir", f"{d}/links",
             "--mocap-port", "14599"],
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        assert proc.stdout is not None
        names = []
        for line in proc.stdout:
            if line.startswith("quad"):
                names.append(line.split()[0])
            if line.strip() == "ready":
                break
        ports = [serial.Serial(f"{d}/links/{n}", 19200, timeout=0) for n in names]
        t_end = time.monotonic() + seconds
        seq = 0
        while time.monotonic() < t_end:
            seq += 1
            sp = Setpoint(0.0, 0.0, 0.0, 1100.0, 0.0, seq=seq & 0xFFFF)
            for p in ports:
                p.write(v2.encode(sp))
                p.read(4096)
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        out = proc.stdout.read()
        _, _status, ru = os.wait4(proc.pid, 0)
        for p in ports:
            p.close()
    m = PERIOD_RE.search(out)
    if m is None:
        raise RuntimeError(f"no period statistics in the emulator's output: {out!r}")
    cpu = (ru.ru_utime + ru.ru_stime) / (seconds + 1.0)
    line = next(ln for ln in out.splitlines() if "loop period error" in ln)
    mx = float(m.group(3)) if m.group(3) else float("nan")
    return float(m.group(1)), float(m.group(2)), mx, cpu, line


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--emu", default=None, help="command that runs firmware-emu (default: ours)")
    ap.add_argument("--vehicles", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--fifo", action="store_true", help="SCHED_FIFO for emulator and baseline")
    args = ap.parse_args()
    emu = shlex.split(args.emu) if args.emu else EMU
    if args.fifo:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        except OSError as e:
            raise SystemExit(f"--fifo: SCHED_FIFO not permitted here ({e})") from None
        emu = ["chrt", "-f", "10", *emu]
        print("scheduling: SCHED_FIFO 10 (emulator and baseline)")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cpus")
    b50, b99 = baseline(min(args.seconds, 5.0))
    if args.fifo:  # the client side streams at normal priority, as a ground station would
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    print(f"baseline: bare 200 Hz sleep loop     p50 {b50:6.3f} ms  p99 {b99:6.3f} ms")
    for n in args.vehicles:
        p50, p99, mx, cpu, line = run(n, args.seconds, emu)
        ratio = p99 / max(b99, 1e-6)
        print(f"emulator, {n} vehicle(s), 20 Hz in:  p50 {p50:6.3f} ms  p99 {p99:6.3f} ms  "
              f"max {mx:6.3f} ms  CPU {100 * cpu:5.1f} % of a core   "
              f"p99 vs baseline {ratio:5.1f}x")  # fmt: skip
        print(f"  {line}")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
