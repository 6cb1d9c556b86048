"""What a finished soak's logs and samples say: geofence excursions of the truth, failsafe
stages warranted or not by a fault window, log gaps, corrupt frames counted and accepted,
memory growth and CPU of each process. `report.checks` judges the result."""

from __future__ import annotations

import itertools
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.soak.alignment import gs_windows
from benchmarks.soak.run import VEHICLES
from groundstation.mcaplog import read_messages, read_metadata
from groundstation.protocol.codecs import ground_encoder
from groundstation.protocol.messages import Setpoint
from groundstation.protocol.parser import vehicle_decoder

STAGE_SLACK_S = 2.5  # a fault window warrants the failsafe stages up to this long after it


def mb_per_hour(samples: list[tuple[float, float]], skip: float = 0.2) -> float | None:
    """Least-squares slope of resident MB over time [MB/h], after the first ``skip`` of each
    stretch of the process's life (an emulator restart re-executes it: its RSS starts again),
    the steepest stretch of at least 20 samples; None without one."""
    pts = [(t, mb) for t, mb in samples if mb > 0.0]  # 0: not yet or no longer readable
    stretches: list[list[tuple[float, float]]] = [[]]
    for p, q in itertools.pairwise([(-math.inf, 0.0), *pts]):
        if stretches[-1] and q[1] < p[1] - 20.0:  # a restart
            stretches.append([])
        stretches[-1].append(q)
    best: float | None = None
    for st in stretches:
        if len(st) < 20:
            continue
        t = np.array([x[0] for x in st])
        m = np.array([x[1] for x in st])
        keep = t >= t[0] + skip * (t[-1] - t[0])
        slope = float(np.polyfit(t[keep], m[keep], 1)[0] * 3600.0)
        best = slope if best is None else max(best, slope)
    return best


def _inside(fence: Any, p: tuple[float, float, float], tol_m: float = 0.01) -> bool:
    """Within the geofence box, give or take ``tol_m`` (a vehicle on the floor is at z ~ 0)."""
    return all(
        lo - tol_m <= x <= hi + tol_m
        for x, (lo, hi) in zip(p, (fence.x, fence.y, fence.z), strict=True)
    )


def _gaps(log: Path) -> float:
    ts = sorted(m.log_time_ns / 1e9 for m in read_messages(log))
    return max((b - a for a, b in itertools.pairwise(ts)), default=math.inf)


def _quantised(sp: Setpoint) -> tuple[float, ...]:
    """What the vehicle decodes of `sp` sent over v2 (its fields quantised)."""
    (back,) = [m for m in vehicle_decoder().feed(ground_encoder().encode(sp))
               if isinstance(m, Setpoint)]  # fmt: skip
    return (back.roll, back.pitch, back.yaw, back.thrust_us, back.yaw_mocap)


def analyse(run: dict[str, Any]) -> dict[str, Any]:
    """What the logs and the samples of `run.fly` say (see the package's docstring)."""
    fence = run["settings"].geofence
    gs = run["gs_log"]
    emus = sorted(run["emu_logs"], key=lambda p: int(read_metadata(p).get("restarts", "0")))
    out: dict[str, Any] = {"faults": run["specs"], "arms": run["arms"]}
    # geofence: the truth, every emulator log
    excursions = 0
    for log in emus:
        for m in read_messages(log, [f"/{v}/truth/pose" for v in VEHICLES]):
            p = m.data["pose"]["position"]
            excursions += not _inside(fence, (p["x"], p["y"], p["z"]))
    out["geofence_excursions"] = excursions
    # failsafe stages the station saw, warranted by a fault window of that vehicle
    windows = gs_windows(gs, emus, run["windows"])
    out["fault_windows_station_clock"] = {
        v: [(round(a, 2), round(b, 2)) for a, b in sorted(w)] for v, w in windows.items()
    }
    stages: list[dict[str, Any]] = []
    for v in VEHICLES:
        prev = "NONE"
        for m in read_messages(gs, [f"/{v}/autopilot"]):
            st = m.data["failsafe_stage"]
            if st != prev and st != "NONE":
                t = m.log_time_ns / 1e9
                ok = any(a <= t <= b + STAGE_SLACK_S for a, b in windows[v])
                stages.append({"vehicle": v, "t": round(t, 2), "stage": st, "warranted": ok})
            prev = st
    out["failsafe_stages"] = stages
    # log gaps
    out["log_gap_s"] = {p.name: round(_gaps(p), 3) for p in [gs, *emus]}
    # corrupt frames: counted by the parsers, and any accepted (a vehicle's set point that no
    # sent one with its sequence number equals)
    sent: dict[str, dict[int, set[tuple[float, ...]]]] = {v: defaultdict(set) for v in VEHICLES}
    for v in VEHICLES:
        for m in read_messages(gs, [f"/{v}/setpoint"]):
            d = m.data
            sp = Setpoint(d["roll"], d["pitch"], d["yaw"], d["thrust_us"], d["yaw_mocap"], d["seq"])
            sent[v][d["seq"] & 0xFF].add(_quantised(sp))  # the wire's sequence number is 8-bit
    accepted = corrupt_accepted = 0
    counted = {"vehicle_bad_crc": 0, "vehicle_frames_bad": 0, "station_frames_bad": 0}
    for log in emus:
        for v in VEHICLES:
            dec = vehicle_decoder()
            for m in read_messages(log, [f"/{v}/fw/trace"]):
                for msg in dec.feed(bytes.fromhex(m.data["rx"])):
                    if isinstance(msg, Setpoint):
                        accepted += 1
                        key = (msg.roll, msg.pitch, msg.yaw, msg.thrust_us, msg.yaw_mocap)
                        corrupt_accepted += key not in sent[v].get(msg.seq, set())
            last = None
            for m in read_messages(log, [f"/{v}/link"]):
                last = m.data
            if last is not None:
                counted["vehicle_bad_crc"] += last["parser"]["bad_crc"]
                counted["vehicle_frames_bad"] += last["frames_bad"]
    for v in VEHICLES:
        last = None
        for m in read_messages(gs, [f"/{v}/link"]):
            last = m.data
        counted["station_frames_bad"] += 0 if last is None else last["frames_bad"]
    out["setpoints_accepted"] = accepted
    out["corrupt_accepted"] = corrupt_accepted
    out["corrupt_counted"] = counted
    # processes: crashes, memory, CPU
    summ = run["summary"]
    out["runtime_error"] = None if summ is None else summ.error
    out["emulator_logs"] = len(emus)
    res: dict[str, Any] = {}
    for name, s in run["samples"].items():
        rss = [(t, mb) for t, mb, _ in s]
        cpu = s[-1][2] - s[0][2] if len(s) > 1 else 0.0
        span = s[-1][0] - s[0][0] if len(s) > 1 else 0.0
        res[name] = {
            "rss_mb_start": round(s[0][1], 1), "rss_mb_end": round(s[-1][1], 1),
            "rss_mb_per_hour": None if (r := mb_per_hour(rss)) is None else round(r, 2),
            "cpu_fraction": round(cpu / span, 3) if span > 0 else None,
            "pids": run["pids"].get(name, []),
        }  # fmt: skip
    out["processes"] = res
    return out
