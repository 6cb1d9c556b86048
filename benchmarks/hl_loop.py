"""The ground station's high-level loop in real time while the real TUI draws: 2 vehicles.

Runs `firmware-emu serve --vehicles 2` (ptys, node-to-node XBee model) and the runtime in its
own process (`RuntimeProcess`), flies both vehicles to set points and holds them there while
this process plays the UI, in one of these ways (`--ui`):

  idle  the baseline: polls the runtime every 5 ms like a UI would, draws nothing
  tui   the real Textual app (`QuadlinkApp`) headless under `App.run_test`: it polls the
        runtime, lays out and renders every panel and the braille plots (redrawn ≤ 10 Hz),
        and each screen update is also encoded to terminal escape sequences as a terminal
        would receive them (only the final write to a tty is missing)
  burn  the old stand-in: polls, and burns 25 ms of pure-Python CPU every 100 ms

The set points are changed every 2 s so that the plots and panels keep changing.

Prints, per rate, scheduling and UI: the scheduling the runtime obtained, period error
p50/p99/max (|Δt − 1/rate| of tick starts after the runtime's warm-up), overruns (periods
> 2/rate), the share of ticks whose wake-up was late (> 1 ms after due) and why (the runtime's
`LoopTrace`), CPU (user + system, /proc) of the runtime, emulator and UI processes over the
flight, as % of one core, plot redraws/s, and ratios against the idle-UI baseline run in the
same process.

    .venv/bin/python benchmarks/hl_loop.py [--seconds 12] [--rates 20,100]
        [--scheduling fifo,normal] [--ui idle,tui]
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import resource
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from textual._compositor import CompositorUpdate  # to encode updates as a terminal would

from groundstation.bus import RunSummary, SetTarget, Snapshot, VehicleAction
from groundstation.runtime.emulator import Emulator, EmulatorOptions
from groundstation.runtime.process import RuntimeProcess
from groundstation.runtime.settings import RuntimeSettings
from groundstation.tui import app as app_module
from groundstation.tui.app import QuadlinkApp
from groundstation.tui.widgets.plots import BrailleChart

TICK = os.sysconf("SC_CLK_TCK")
SIZE = (140, 46)
TARGETS = {  # set points, cycled every 2 s
    "quad1": ((1.0, 0.0, 1.0), (0.5, 0.5, 1.2)),
    "quad2": ((-1.0, 1.5, 1.0), (-0.5, 1.0, 0.8)),
}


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


def ready(snap: Snapshot | None) -> bool:
    return snap is not None and all(
        v.vehicle_mode == "DISARMED" and v.position is not None for v in snap.vehicles
    )


def armed(snap: Snapshot | None) -> bool:
    return snap is not None and all(v.armed for v in snap.vehicles)


class DrawingApp(QuadlinkApp):
    """The operator's app; headless, each screen update is still encoded for a terminal."""

    CSS_PATH = str(Path(app_module.__file__).with_name("quadlink.tcss"))  # not ours: the app's
    encoded_bytes = 0

    def _display(self, screen: Any, renderable: Any) -> None:
        if self.is_headless and isinstance(renderable, CompositorUpdate):
            self.encoded_bytes += len(renderable.render_segments(self.console))
        super()._display(screen, renderable)

    def redraws(self) -> int:
        return sum(c.redraws for c in self.query(BrailleChart))


class Ui:
    """The UI side of one case: waits, polls (or lets the app poll), sends requests."""

    def __init__(self, client: RuntimeProcess, mode: str) -> None:
        self.client = client
        self.mode = mode
        self.snap: Snapshot | None = None
        self.app: DrawingApp | None = None
        self._next_draw = time.monotonic()

    def snapshot(self) -> Snapshot | None:
        return self.app.snapshot if self.app is not None else self.snap

    async def run(self, seconds: float, until: Callable[[Snapshot | None], bool] | None = None,
                  every: Callable[[], None] | None = None) -> bool:  # fmt: skip
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if self.app is None:  # idle / burn: poll here (the app polls by itself)
                for m in self.client.poll():
                    if isinstance(m, Snapshot):
                        self.snap = m
            if until is not None and until(self.snapshot()):
                return True
            if every is not None:
                every()
            now = time.monotonic()
            if self.mode == "burn" and now >= self._next_draw:
                self._next_draw = now + 0.1
                burn(0.025)
            await asyncio.sleep(0.005 if self.app is None else 0.05)
        return False


async def fly(ui: Ui, seconds: float, tag: str, pids: tuple[int, int]) -> dict[str, float]:
    client = ui.client
    if not await ui.run(30.0, ready):
        raise SystemExit(f"{tag}: vehicles never became ready")
    client.send(VehicleAction("*", "arm"))
    if not await ui.run(5.0, armed):
        raise SystemExit(f"{tag}: arming failed")
    step = [0]
    next_at = [time.monotonic()]

    def retarget() -> None:
        if time.monotonic() >= next_at[0]:
            for name, sps in TARGETS.items():
                client.send(SetTarget(name, sps[step[0] % len(sps)]))
            step[0] += 1
            next_at[0] = time.monotonic() + 2.0

    redraws0 = ui.app.redraws() if ui.app is not None else 0
    c0 = (proc_cpu(pids[0]), proc_cpu(pids[1]), self_cpu(), time.monotonic())
    await ui.run(seconds, every=retarget)
    c1 = (proc_cpu(pids[0]), proc_cpu(pids[1]), self_cpu(), time.monotonic())
    redraws = (ui.app.redraws() - redraws0) if ui.app is not None else 0
    client.send(VehicleAction("*", "land"))
    await ui.run(3.0)
    wall = c1[3] - c0[3]
    snap = ui.snapshot()
    lat = [v.link.latency_p99_s for v in snap.vehicles] if snap else []
    return {
        "cpu_runtime_pct": 100 * (c1[0] - c0[0]) / wall,
        "cpu_emulator_pct": 100 * (c1[1] - c0[1]) / wall,
        "cpu_ui_pct": 100 * (c1[2] - c0[2]) / wall,
        "redraws_per_s": redraws / wall,
        "latency_p99_ms": 1e3 * max((x for x in lat if x is not None), default=0.0),
    }


async def case(rate: float, ui_mode: str, seconds: float, tmp: Path, sched: str) -> dict[str, Any]:
    tag = f"{rate:g}hz-{sched}-{ui_mode}"
    emu = Emulator(
        EmulatorOptions(
            vehicles=2, calibration_s=1.0, log=tmp / f"emu-{tag}.mcap", realtime=sched == "fifo"
        )
    )
    emu.start()
    opts = emu.runtime_options(
        tmp / f"gs-{tag}.mcap", settings=RuntimeSettings(rate_hz=rate, scheduling=sched)
    )
    client = RuntimeProcess(opts)
    ui = Ui(client, ui_mode)
    try:
        assert emu.proc is not None and client.pid is not None
        pids = (client.pid, emu.proc.pid)
        if ui_mode == "tui":
            ui.app = DrawingApp(client, title="quadlink benchmark")
            async with ui.app.run_test(size=SIZE) as pilot:
                row = await fly(ui, seconds, tag, pids)
                await pilot.press("ctrl+q")
        else:
            row = await fly(ui, seconds, tag, pids)
    finally:
        summary: RunSummary | None = client.stop()
        emu.close()
    if summary is None or summary.error:
        raise SystemExit(f"{tag}: the runtime failed: {summary and summary.error}")
    trace = getattr(summary, "trace", None) or {}  # (older runtimes had none)
    return row | {
        "scheduling": summary.scheduling,
        "p50_ms": (summary.period_error_p50_s or 0.0) * 1e3,
        "p99_ms": (summary.period_error_p99_s or 0.0) * 1e3,
        "max_ms": summary.period_error_max_s * 1e3,
        "overruns": float(summary.overruns),
        "late_pct": 100 * trace.get("late_share", math.nan),
        "late_why": trace.get("late_why", ""),
        "wake99_ms": 1e3 * (trace.get("wake_late_p99_s") or 0.0),
        "work99_ms": 1e3 * (trace.get("work_p99_s") or 0.0),
        "gc_max_ms": 1e3 * (trace.get("gc_max_s") or 0.0),
        "input_max_ms": 1e3 * (trace.get("input_max_s") or 0.0),
    }


COLS = (("p50 ms", "p50_ms"), ("p99 ms", "p99_ms"), ("max ms", "max_ms"),
        ("overrun", "overruns"), ("rt cpu%", "cpu_runtime_pct"),
        ("emu cpu%", "cpu_emulator_pct"), ("ui cpu%", "cpu_ui_pct"),
        ("redraw/s", "redraws_per_s"), ("late %", "late_pct"), ("wake99", "wake99_ms"),
        ("work99", "work99_ms"), ("gc max", "gc_max_ms"), ("in max", "input_max_ms"),
        ("lat99 ms", "latency_p99_ms"))  # fmt: skip


async def amain(args: argparse.Namespace) -> None:
    uis = args.ui.split(",")
    print(f"HL loop benchmark: 2 vehicles over ptys, {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.2f}, {args.seconds:g} s of flight per case, UI {uis}")  # fmt: skip
    with tempfile.TemporaryDirectory() as d:
        for rate in (float(r) for r in args.rates.split(",")):
            for sched in args.scheduling.split(","):
                rows: dict[str, dict[str, Any]] = {}
                for u in uis:
                    try:
                        rows[u] = await case(rate, u, args.seconds, Path(d), sched)
                    except (SystemExit, Exception) as e:  # one failed case, not the whole run
                        print(f"  {rate:g} Hz {sched} {u}: failed: {e!r}")
                print(f"\n{rate:g} Hz, scheduling asked {sched}, load {os.getloadavg()[0]:.2f}")
                print(f"  {'ui':<6} {'got':<22} " + " ".join(f"{c:>8}" for c, _ in COLS))
                for u, r in rows.items():
                    print(f"  {u:<6} {r['scheduling']:<22} "
                          + " ".join(f"{r[k]:8.3f}" for _, k in COLS)
                          + (f"  late: {r['late_why']}" if r["late_why"] else ""))  # fmt: skip
                base = rows.get(uis[0])
                for u, r in rows.items():
                    if base is None or u == uis[0]:
                        continue
                    ratio = r["p99_ms"] / base["p99_ms"] if base["p99_ms"] > 0 else math.nan
                    cpu = r["cpu_runtime_pct"] / max(base["cpu_runtime_pct"], 1e-9)
                    verdict = ""
                    if rate == 20:
                        verdict = f"; p99 <= 2 ms at 20 Hz: {r['p99_ms'] <= 2.0}"
                    print(f"  {u}/{uis[0]} UI: p99 period error x{ratio:.2f}, "
                          f"runtime CPU x{cpu:.2f}{verdict}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=12.0, help="flight time per case")
    ap.add_argument("--rates", default="20,100")
    ap.add_argument(
        "--scheduling",
        default="fifo,normal",
        help="comma list of fifo, nice, normal (asked; the table shows what was got)",
    )
    ap.add_argument("--ui", default="idle,tui", help="comma list of idle, tui, burn; the first "
                    "is the baseline the others are compared with")  # fmt: skip
    asyncio.run(amain(ap.parse_args()))


if __name__ == "__main__":
    main()
