"""The soak's fault windows on the station's clock, so that its failsafe stages can be judged.

The faults are planned on the run's clock (the first emulator's time 0); each restart starts a
new emulator log on a new clock (its metadata's `fault_offset_s`: the run time at its 0), and
the station logs on its own clock. `gs_windows` moves each log's planned windows onto the
station's clock by the offset that makes that log's truth meet the motion capture the station
received (`replay.clock_offset`), and adds each restart's window from the station's loss of the
port to after it reopened.
"""

from __future__ import annotations

import math
from pathlib import Path

from benchmarks.soak.run import VEHICLES, Windows
from groundstation.mcaplog import read_messages, read_metadata
from groundstation.replay import VehicleSeries, clock_offset, vehicle_series

RESTART_SETTLE_S = 5.0  # after the port reopens: boot and calibration, failsafes warranted


def gs_windows(gs: Path, emus: list[Path], plan: Windows) -> Windows:
    """Per vehicle, the windows that warrant a failsafe stage, on the station's clock: each
    emulator log's planned outages and dropouts moved by that log's clock offset (its truth
    against the station's motion capture: `replay.clock_offset`; else the station's reconnect
    after the restart), and each restart from the station's loss of the port to
    `RESTART_SETTLE_S` after it reopened."""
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
    seen = vehicle_series(read_messages(gs, [f"/{v}/mocap/pose" for v in VEHICLES]), VEHICLES)
    out: Windows = {v: [] for v in VEHICLES}
    for k, log in enumerate(emus):
        run0 = float(read_metadata(log).get("fault_offset_s", "0"))  # run time at this log's 0
        # a first guess: the station's reconnect after the restart (log 0: anywhere in a minute)
        guess, span = (back[k - 1], 3.0) if 0 < k <= len(back) else (0.0, 60.0)
        truth = vehicle_series(
            read_messages(log, [f"/{v}/truth/state" for v in VEHICLES]), VEHICLES
        )
        d = None
        for v in VEHICLES:
            tp = truth.get(v, VehicleSeries()).truth_p
            rx = seen.get(v, VehicleSeries()).mocap_p
            if tp is not None and rx is not None:
                fine = clock_offset(tp.shifted(guess), rx, max_offset_s=span)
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
            out[v].append((t_lost, t_back + RESTART_SETTLE_S))
    return out
