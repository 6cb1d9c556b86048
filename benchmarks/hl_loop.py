"""The ground station's high-level loop in real time: period error and CPU, 2 vehicles.

Runs `firmware-emu serve --vehicles 2` (ptys, node-to-node XBee model) and the runtime in its
own process (`RuntimeProcess`), flies both vehicles to a set point and holds them there, while
the parent process plays the UI: it polls the runtime like the TUI does and, in the "busy"
case, burns CPU like a Textual redraw (25 ms of pure-Python work every 100 ms, the cost the
issue quotes for a textual-plotext redraw, at the TUI's 10 Hz redraw cap). The baseline in
the same run is the same flight with an idle UI (poll only).

Prints, per rate (20 and 100 Hz) and UI: period error p50/p99/max (|Δt − 1/rate| of tick
starts, whole run), overruns, CPU (user + system, /proc) of runtime, emulator and UI processes
over the flight, as % of one core, set point → applied latency p50/p99, and the ratio busy/idle.

    .venv/bin/python benchmarks/hl_loop.py [--seconds 12] [--rates 20,100]
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from groundstation.bus import SetTarget, Snapshot, VehicleAction
from groundstation.config import StationSettings, default_vehicles
from groundstation.emulate import Emulator, EmulatorOptions
from groundstation.runtime import RunSummary, RuntimeOptions, RuntimeProcess
from groundstation.runtime_core import VehicleLink

TICK = os.sysconf("SC_CLK_TCK")


def proc_cpu(pid: int) -> float:
    """user + system CPU seconds of a live process (from /proc/PID/stat)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def self_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_utime + ru.ru_stime


def burn(seconds: float) -> None:
    end = time.perf_counter() + seconds
    x = 0
    while time.perf_counter() < end:
        for i in range(200):
            x += i * i


class Ui:
    """Stands in for the TUI: polls the client, optionally 'draws' (burns CPU) at 10 Hz."""

    def __init__(self, client: RuntimeProcess, busy: bool) -> None:
        self.client = client
        self.busy = busy
        self.snap: Snapshot | None = None
        self._next_draw = time.monotonic()

    def run(self, seconds: float, until: object = None) -> bool:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            for m in self.client.poll():
                if isinstance(m, Snapshot):
                    self.snap = m
            if callable(until) and until(self.snap):
                return True
            now = time.monotonic()
            if self.busy and now >= self._next_draw:
                self._next_draw = now + 0.1
                burn(0.025)
            time.sleep(0.005)
        return False


def ready(snap: Snapshot | None) -> bool:
    return snap is not None and all(
        v.vehicle_mode == "DISARMED" and v.position is not None for v in snap.vehicles
    )


def armed(snap: Snapshot | None) -> bool:
    return snap is not None and all(v.armed for v in snap.vehicles)


def case(rate: float, busy: bool, seconds: float, tmp: Path, sched: str) -> dict[str, float]:
    tag = f"{rate:g}hz-{'busy' if busy else 'idle'}"
    emu = Emulator(
        EmulatorOptions(
            vehicles=2, calibration_s=1.0, log=tmp / f"emu-{tag}.mcap", realtime=sched == "fifo"
        )
    )
    emu.start()
    opts = RuntimeOptions(
        vehicles=default_vehicles(2),
        links=tuple(VehicleLink(n, u) for n, u in emu.ports.items()),
        mocap_url=emu.mocap_url,
        settings=StationSettings(rate_hz=rate, scheduling=sched),
        log_path=str(tmp / f"gs-{tag}.mcap"),
    )
    client = RuntimeProcess(opts)
    ui = Ui(client, busy)
    try:
        if not ui.run(30.0, ready):
            raise SystemExit(f"{tag}: vehicles never became ready")
        client.send(VehicleAction("*", "arm"))
        if not ui.run(5.0, armed):
            raise SystemExit(f"{tag}: arming failed")
        client.send(SetTarget("quad1", (1.0, 0.0, 1.0)))
        client.send(SetTarget("quad2", (-1.0, 1.5, 1.0)))
        assert emu.proc is not None and client.pid is not None
        c0 = (proc_cpu(client.pid), proc_cpu(emu.proc.pid), self_cpu(), time.monotonic())
        ui.run(seconds)
        c1 = (proc_cpu(client.pid), proc_cpu(emu.proc.pid), self_cpu(), time.monotonic())
        client.send(VehicleAction("*", "land"))
        ui.run(4.0)
        snap = ui.snap
    finally:
        summary: RunSummary | None = client.stop()
        emu.close()
    if summary is None:
        raise SystemExit(f"{tag}: no summary from the runtime")
    wall = c1[3] - c0[3]
    lat = [v.link.latency_p50_s for v in snap.vehicles] if snap else []
    lat99 = [v.link.latency_p99_s for v in snap.vehicles] if snap else []
    return {
        "p50_ms": (summary.period_error_p50_s or 0.0) * 1e3,
        "p99_ms": (summary.period_error_p99_s or 0.0) * 1e3,
        "max_ms": summary.period_error_max_s * 1e3,
        "overruns": float(summary.overruns),
        "ticks": float(summary.ticks),
        "cpu_runtime_pct": 100 * (c1[0] - c0[0]) / wall,
        "cpu_emulator_pct": 100 * (c1[1] - c0[1]) / wall,
        "cpu_ui_pct": 100 * (c1[2] - c0[2]) / wall,
        "latency_p50_ms": 1e3 * max((x for x in lat if x is not None), default=0.0),
        "latency_p99_ms": 1e3 * max((x for x in lat99 if x is not None), default=0.0),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=12.0, help="flight time per case")
    ap.add_argument("--rates", default="20,100")
    ap.add_argument("--scheduling", default="fifo", choices=["fifo", "nice", "normal"])
    args = ap.parse_args()
    print(f"HL loop benchmark: 2 vehicles over ptys, {os.cpu_count()} CPUs, "
          f"{args.seconds:g} s of flight per case, scheduling {args.scheduling}")  # fmt: skip
    cols = ("p50 ms", "p99 ms", "max ms", "overrun", "rt cpu%", "emu cpu%", "ui cpu%",
            "lat p50", "lat p99")  # fmt: skip
    keys = ("p50_ms", "p99_ms", "max_ms", "overruns", "cpu_runtime_pct", "cpu_emulator_pct",
            "cpu_ui_pct", "latency_p50_ms", "latency_p99_ms")  # fmt: skip
    with tempfile.TemporaryDirectory() as d:
        for rate in (float(r) for r in args.rates.split(",")):
            rows = {busy: case(rate, busy, args.seconds, Path(d), args.scheduling)
                    for busy in (False, True)}  # fmt: skip
            print(f"{'case':<12} " + " ".join(f"{c:>8}" for c in cols))
            for busy, r in rows.items():
                name = f"{rate:g} Hz {'busy' if busy else 'idle'}"
                print(f"{name:<12} " + " ".join(f"{r[k]:8.3f}" for k in keys))
            idle, hot = rows[False], rows[True]
            ratio = hot["p99_ms"] / idle["p99_ms"] if idle["p99_ms"] > 0 else float("nan")
            cpu = hot["cpu_runtime_pct"] / max(idle["cpu_runtime_pct"], 1e-9)
            verdict = ""
            if rate == 20:
                verdict = f"; p99 <= 2 ms at 20 Hz with a busy UI: {hot['p99_ms'] <= 2.0}"
            print(f"  busy/idle UI at {rate:g} Hz: p99 period error x{ratio:.2f}, "
                  f"runtime CPU x{cpu:.2f}{verdict}")  # fmt: skip


if __name__ == "__main__":
    main()
