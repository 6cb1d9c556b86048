"""The soak's verdict: `checks` (each with whether it holds and why) and the report's lines."""

from __future__ import annotations

import math
from typing import Any

Check = tuple[str, bool, str]  # (check, holds, detail)


def checks(r: dict[str, Any], duration_s: float) -> list[Check]:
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


def report_lines(r: dict[str, Any], cs: list[Check], duration_s: float) -> list[str]:
    """The human-readable report of a result `r` (`analysis.analyse`, plus the run's wall time,
    load and logs) and its checks."""
    lines = [
        f"soak {duration_s:g} s, logs in {r['logs']}; load average {r['load_average']}",
        "faults: " + " ".join(r["faults"]),
        f"failsafe stages: {r['failsafe_stages']}",
    ]
    for name, p in r["processes"].items():
        rss = f"RSS {p['rss_mb_start']} -> {p['rss_mb_end']} MB ({p['rss_mb_per_hour']} MB/h)"
        lines.append(f"{name:9s} {rss}, CPU {p['cpu_fraction']} of a core")
    lines += [f"  [{'ok' if ok else 'FAIL'}] {c}: {d}" for c, ok, d in cs]
    return lines
