"""The soak's run: the emulator (two vehicles over ptys, faults by `--fault`) and the station's
runtime, each in its own process, flown by `Operator` while this process samples them.

`fault_plan` places the faults in proportion to the duration; `fly` runs it all and returns the
raw facts (processes, samples, events, the logs' paths) that `analysis.analyse` reads.
"""

from __future__ import annotations

import math
import os
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.bus import EventRecord, SetTarget, Snapshot, VehicleAction, VehicleView
from groundstation.runtime.emulator import Emulator, EmulatorOptions
from groundstation.runtime.process import RuntimeProcess
from groundstation.runtime.settings import RuntimeSettings

VEHICLES = ("quad1", "quad2")
HOME = {"quad1": (0.6, 0.0), "quad2": (-0.6, 0.0)}  # square centres, 1.2 m apart
SQUARE = ((0.4, 0.4), (0.4, -0.4), (-0.4, -0.4), (-0.4, 0.4))
HEIGHT_M = 1.0
LEG_S = 4.0  # one corner per leg
# At most this far per set point: a link lost while accelerating holds the last attitude for
# 0.5 s, then levels and coasts until the motors stop at 2 s (measured: a 1.75 m step lost at
# takeoff coasted 3.4 m, past the 3 m fence), so the legs are short and the fence 2 m away.
HOP_M = 0.8
PAGE = 4096

Windows = dict[str, list[tuple[float, float]]]  # per vehicle, fault windows (start, end) [s]


def fault_plan(duration_s: float) -> tuple[list[str], Windows]:
    """The `--fault` specs, and per vehicle the outage and dropout windows (start, end) in the
    emulator's run time [s] (restarts are found in the logs: `alignment.gs_windows`)."""
    d = duration_s
    frac = {"o1": 0.30, "o2": 0.55, "r1": 0.40, "r2": 0.75, "m1": 0.20, "m2": 0.65}
    at = {k: round(f * d, 1) for k, f in frac.items()}
    specs = [
        "loss=5%",
        "ber=1e-4",
        f"outage@{at['o1']}s+3s:quad1",
        f"outage@{at['o2']}s+3s:quad2",
        f"restart@{at['r1']}s",
        f"restart@{at['r2']}s",
        f"mocap-dropout@{at['m1']}s+2s:quad1",
        f"mocap-dropout@{at['m2']}s+2s:quad2",
    ]
    windows = {
        "quad1": [(at["o1"], at["o1"] + 3.0), (at["m1"], at["m1"] + 2.0)],
        "quad2": [(at["o2"], at["o2"] + 3.0), (at["m2"], at["m2"] + 2.0)],
    }
    return specs, windows


class Operator:
    """Arms each vehicle when it can be, then flies it round its square; again after a reset."""

    def __init__(self, client: RuntimeProcess) -> None:
        self.client = client
        self.corner = dict.fromkeys(VEHICLES, 0)
        self.leg_t = dict.fromkeys(VEHICLES, -math.inf)
        self.arm_t = dict.fromkeys(VEHICLES, -math.inf)
        self.arms = dict.fromkeys(VEHICLES, 0)

    def step(self, t: float, snap: Snapshot) -> None:
        for v in snap.vehicles:
            self._vehicle(t, v)

    def _vehicle(self, t: float, v: VehicleView) -> None:
        n = v.name
        ready = (v.link.state == "connected" and v.vehicle_mode == "DISARMED" and not v.led_on
                 and v.mocap_age_s is not None and v.mocap_age_s < 0.2)  # fmt: skip
        if not v.armed:
            if ready and v.station_mode == "idle" and t - self.arm_t[n] > 2.0:
                self.client.send(VehicleAction(n, "arm"))
                self.arm_t[n] = t
                self.arms[n] += 1
                self.leg_t[n] = -math.inf
            return
        if t - self.leg_t[n] >= LEG_S and v.station_mode in ("idle", "hold", "goto"):
            cx, cy = HOME[n]
            dx, dy = SQUARE[self.corner[n] % len(SQUARE)]
            goal = np.array((cx + dx, cy + dy, HEIGHT_M))
            here = np.array(v.position if v.position is not None else goal)
            step = goal - here
            dist = float(np.linalg.norm(step))
            if dist > HOP_M:  # far from the square (after a failsafe landing): hop towards it
                goal = here + step * (HOP_M / dist)
                goal[2] = HEIGHT_M
            else:
                self.corner[n] += 1
            self.client.send(SetTarget(n, (float(goal[0]), float(goal[1]), float(goal[2]))))
            self.leg_t[n] = t


def _rss_cpu(pid: int) -> tuple[float, float] | None:
    """(resident MB, CPU seconds) of a live process, from /proc."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        rss_pages = int(Path(f"/proc/{pid}/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return None
    ticks = os.sysconf("SC_CLK_TCK")
    return rss_pages * PAGE / 1e6, (int(stat[11]) + int(stat[12])) / ticks


def fly(duration_s: float, out: Path, seed: int) -> dict[str, Any]:
    """Run the soak; the raw facts (processes, samples, paths) for `analysis.analyse`."""
    specs, windows = fault_plan(duration_s)
    emu = Emulator(EmulatorOptions(vehicles=2, calibration_s=2.0, log=out / "emu.mcap",
                                   seed=seed, faults=specs))  # fmt: skip
    emu.start(timeout=60.0)
    settings = RuntimeSettings()
    client = RuntimeProcess(emu.runtime_options(out / "gs.mcap", settings=settings))
    op = Operator(client)
    samples: dict[str, list[tuple[float, float, float]]] = defaultdict(list)
    events: list[EventRecord] = []
    pids_seen: dict[str, set[int]] = defaultdict(set)
    t0 = time.monotonic()
    next_sample = 0.0
    snap: Snapshot | None = None
    try:
        while (t := time.monotonic() - t0) < duration_s:
            for item in client.poll():
                if isinstance(item, Snapshot):
                    snap = item
                elif isinstance(item, EventRecord):
                    events.append(item)
            if snap is not None:
                op.step(t, snap)
            if t >= next_sample:
                next_sample = t + 1.0
                epid = None if emu.proc is None else emu.proc.pid
                procs = {"runtime": client.pid, "emulator": epid, "operator": os.getpid()}
                for name, pid in procs.items():
                    if pid is not None and (rc := _rss_cpu(pid)) is not None:
                        samples[name].append((t, *rc))
                        pids_seen[name].add(pid)
            time.sleep(0.05)
        client.send(VehicleAction("*", "land"))
        time.sleep(3.0)
    finally:
        summ = client.stop()
        emu.close()
    return {
        "duration_s": duration_s, "specs": specs, "windows": windows, "settings": settings,
        "samples": samples, "pids": {k: sorted(v) for k, v in pids_seen.items()},
        "events": events, "summary": summ, "arms": op.arms, "emulator_starts": emu.starts,
        "gs_log": out / "gs.mcap", "emu_logs": sorted(out.glob("emu*.mcap")),
    }  # fmt: skip
