"""Soak: two vehicles fly a repeating pattern over ptys under faults, with every loss counted.

    .venv/bin/python benchmarks/soak.py [--duration 600] [--out DIR] [--seed N] [--json]

The real thing end to end: `firmware-emu serve` (the firmware twin and the physics, two
vehicles, on ptys) started by the ground station's `Emulator` with `--fault` specs, the
ground-station runtime in its own process (`RuntimeProcess`), and this script as the operator:
each vehicle, whenever it is calibrated, disarmed and seen, is armed and flown round its square
(1 m sides at 1 m, one corner every `LEG_S`), again after every failsafe or restart. Faults,
placed in proportion to the duration (the run's clock, the emulator's time 0):

- 5 % packet loss and a bit error rate of 1e-4 on both links, all the time;
- one 3 s outage per vehicle (quad1 at 30 %, quad2 at 55 % of the run);
- two emulator restarts (40 % and 75 %);
- a 2 s motion-capture dropout per vehicle (quad1 at 20 %, quad2 at 65 %).

It reports, from the logs read back and the processes watched:

- crashes: any process that died unasked (the emulator's own restarts are asked);
- geofence excursions of the truth (the emulator's log) outside the runtime's geofence: must be 0;
- failsafe stages entered (the ground station's /VEH/autopilot), each warranted or not by a
  fault window of that vehicle (outage, dropout or restart, plus 2.5 s for the stages to run);
- the log gaps of each file (longest silence between messages) against the outages;
- corrupt frames counted (the vehicles' parsers, the station's) against accepted: every set
  point a vehicle accepted (decoded from its /VEH/fw/trace bytes) must equal, quantised, one
  the station sent with that sequence number (none may be accepted corrupt under v2's CRC);
- resident memory of each process (least squares, MB per hour, after the first 20 %) and CPU.

Exit status 0 when every check holds (see `checks`), 1 otherwise.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import pickle
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.bus import EventRecord, SetTarget, Snapshot, VehicleAction, VehicleView
from groundstation.mcaplog.reader import read_messages
from groundstation.protocol.codecs import codec_for
from groundstation.protocol.messages import Setpoint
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
STAGE_SLACK_S = 2.5  # a fault window warrants the failsafe stages up to this long after it
PAGE = 4096


def fault_plan(duration_s: float) -> tuple[list[str], dict[str, list[tuple[float, float]]]]:
    """The `--fault` specs, and per vehicle the outage and dropout windows (start, end) in the
    emulator's run time [s] (restarts are found in the logs: `gs_windows`)."""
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


def _metadata(log: Path) -> dict[str, str]:
    from mcap.reader import make_reader

    with log.open("rb") as f:
        for m in make_reader(f).iter_metadata():
            if m.name == "quadlink":
                return dict(m.metadata)
    return {}


def _series(log: Path, topic: str, stamped: bool) -> Any:
    from groundstation.mcaplog.payloads import timestamp_s
    from groundstation.replay.truth import Series

    t, x = [], []
    for m in read_messages(log, [topic]):
        p = m.data["pose"]["position"]
        ts = timestamp_s(m.data.get("timestamp")) if stamped else None
        t.append(m.log_time_ns / 1e9 if ts is None else ts)
        x.append((p["x"], p["y"], p["z"]))
    return Series.of(t, x) if len(t) >= 3 else None


def gs_windows(
    gs: Path, emus: list[Path], plan: dict[str, list[tuple[float, float]]]
) -> dict[str, list[tuple[float, float]]]:
    """Per vehicle, the windows that warrant a failsafe stage, on the station's clock: each
    emulator log's planned outages and dropouts moved by that log's clock offset (its truth
    against the station's motion capture: `replay.clock_offset`; else the station's reconnect
    after the restart), and each restart from the station's loss of the port to 5 s after it
    reopened (boot, calibration)."""
    from groundstation.replay.truth import clock_offset

    events = [(m.log_time_ns / 1e9, m.data["message"]) for m in read_messages(gs, ["/events"])]
    lost = [
        t
        for t, msg in events
        if msg.startswith(f"{VEHICLES[0]}: link lost (") and "end of file" in msg
    ]
    back = [
        t
        for t, msg in events
        if msg.startswith(f"{VEHICLES[0]}: link up again (") and "opened" in msg
    ]
    out: dict[str, list[tuple[float, float]]] = {v: [] for v in VEHICLES}
    for k, log in enumerate(emus):
        run0 = float(_metadata(log).get("fault_offset_s", "0"))  # run time at this log's 0
        # a first guess: the station's reconnect after the restart (log 0: anywhere in a minute)
        guess, span = (back[k - 1], 3.0) if 0 < k <= len(back) else (0.0, 60.0)
        d = None
        for v in VEHICLES:
            truth = _series(log, f"/{v}/truth/pose", False)
            seen = _series(gs, f"/{v}/mocap/pose", True)
            if truth is not None and seen is not None:
                fine = clock_offset(truth.shifted(guess), seen, max_offset_s=span)
                d = None if fine is None else guess + fine
            if d is not None:
                break
        if d is None and k > 0:
            d = guess
        if d is None:
            continue
        end_local = max((m.log_time_ns / 1e9 for m in read_messages(log)), default=0.0)
        for v in VEHICLES:
            for a, b in plan[v]:
                if run0 <= a <= run0 + end_local:
                    out[v].append((a - run0 + d, b - run0 + d))
    for i, t_lost in enumerate(lost):
        t_back = back[i] if i < len(back) else math.inf
        for v in VEHICLES:
            out[v].append((t_lost, t_back + 5.0))
    return out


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


def fly(duration_s: float, out: Path, seed: int) -> dict[str, Any]:
    """Run the soak; the raw facts (processes, samples, paths) for `analyse`."""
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
    enc, dec = codec_for("v2", "ground").encoder, codec_for("v2", "vehicle").decoder
    (back,) = [m for m in dec.feed(enc.encode(sp)) if isinstance(m, Setpoint)]
    return (back.roll, back.pitch, back.yaw, back.thrust_us, back.yaw_mocap)


def analyse(run: dict[str, Any]) -> dict[str, Any]:
    """What the logs and the samples say (see the module docstring); `checks` judges it."""
    fence = run["settings"].geofence
    gs = run["gs_log"]
    emus = sorted(run["emu_logs"], key=lambda p: int(_metadata(p).get("restarts", "0")))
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
            dec = codec_for("v2", "vehicle").decoder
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


def checks(r: dict[str, Any], duration_s: float) -> list[tuple[str, bool, str]]:
    """(check, holds, detail) for the report and the exit status."""
    unwarranted = [s for s in r["failsafe_stages"] if not s["warranted"]]
    longest_outage = 8.0  # a restart: down, boot, reconnect
    gs_gap = r["log_gap_s"].get("gs.mcap", math.inf)
    return [
        ("no crash", r["runtime_error"] is None and r["processes"]["runtime"]["pids"] != [],
         f"runtime error {r['runtime_error']}"),
        ("the emulator restarted as asked", r["emulator_logs"] == 3,
         f"{r['emulator_logs']} emulator logs (1 + 2 restarts)"),
        ("geofence never left", r["geofence_excursions"] == 0,
         f"{r['geofence_excursions']} truth samples outside"),
        ("every failsafe stage warranted", not unwarranted, f"{len(unwarranted)} unwarranted"),
        ("both vehicles flew", all(n >= 1 for n in r["arms"].values()), f"arms {r['arms']}"),
        ("no corrupt frame accepted", r["corrupt_accepted"] == 0,
         f"{r['corrupt_accepted']} of {r['setpoints_accepted']} set points"),
        ("corrupt frames were counted", r["corrupt_counted"]["vehicle_frames_bad"] > 0,
         f"{r['corrupt_counted']}"),
        ("station log without a gap over 1 s", gs_gap < 1.0, f"longest {gs_gap:.3f} s"),
        ("emulator logs without a gap over the outage",
         all(g < longest_outage for k, g in r["log_gap_s"].items() if k != "gs.mcap"),
         f"{r['log_gap_s']}"),
    ]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="seconds of flight [600]")
    ap.add_argument("--out", type=Path, default=None, help="where the logs go [a temp dir]")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json", action="store_true", help="print the result as JSON last")
    ap.add_argument("--analyse", type=Path, default=None, metavar="DIR",
                    help="analyse a finished soak again (its run.pickle); fly nothing")  # fmt: skip
    a = ap.parse_args(argv)
    if a.duration < 30.0:
        ap.error("--duration must be at least 30 s (the faults are placed in proportion)")
    out = a.out or Path(tempfile.mkdtemp(prefix="quadlink-soak-"))
    out.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    if a.analyse is not None:
        out = a.analyse
        with (out / "run.pickle").open("rb") as f:
            run = pickle.load(f)
        a.duration = run["duration_s"]
    else:
        run = fly(a.duration, out, a.seed)
        with (out / "run.pickle").open("wb") as f:  # analyse again without flying: --analyse
            pickle.dump(run, f)
    r = analyse(run)
    r["wall_s"] = round(time.monotonic() - t0, 1)
    r["load_average"] = [round(load0, 2), round(os.getloadavg()[0], 2)]
    r["logs"] = str(out)
    cs = checks(r, a.duration)
    r["checks"] = [{"check": c, "ok": ok, "detail": d} for c, ok, d in cs]
    print(f"soak {a.duration:g} s, logs in {out}; load average {r['load_average']}")
    print("faults: " + " ".join(r["faults"]))
    print(f"failsafe stages: {r['failsafe_stages']}")
    for name, p in r["processes"].items():
        rss = f"RSS {p['rss_mb_start']} -> {p['rss_mb_end']} MB ({p['rss_mb_per_hour']} MB/h)"
        print(f"{name:9s} {rss}, CPU {p['cpu_fraction']} of a core")
    for c, ok, d in cs:
        print(f"  [{'ok' if ok else 'FAIL'}] {c}: {d}")
    if a.json:
        print(json.dumps(r, default=str))
    return 0 if all(ok for _, ok, _ in cs) else 1


if __name__ == "__main__":
    sys.exit(main())
