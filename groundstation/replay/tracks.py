"""The station's estimates against the emulator's truth, from logged messages. Pure.

`truth_tracks` gathers, per vehicle with both, the truth (`/VEH/truth/state`) and the
station's estimates (`/VEH/station`) into `replay_truth.Tracks`, moving the truth onto the
station's clock by `replay_truth.clock_offset` when the logs did not align their clocks
themselves; `truth_check` turns a vehicle's tracks into the `TruthCheck` a snapshot carries.
Reading and merging the files is `replay.merged_messages`'s (I/O), not this module's.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from groundstation.bus import TruthCheck
from groundstation.mcaplog.payloads import timestamp_s
from groundstation.mcaplog.reader import LoggedMessage
from groundstation.replay.fold import xyz
from groundstation.replay.truth import WINDOW_S, Series, Tracks, clock_offset


def truth_tracks(
    messages: Iterable[LoggedMessage], vehicles: Sequence[str], estimate_offset: bool = True
) -> dict[str, Tracks]:
    """Per vehicle with both truth (`truth/state`) and estimates (`station`): the series, and
    with ``estimate_offset`` (logs without a clock origin) the truth moved onto the station's
    clock by the offset that makes it meet what the station received (`mocap/pose`; 0 without
    one, or when the vehicle never moved). With the clocks aligned by the logs themselves the
    lag then includes the transport delay from the emulator to the station."""
    cols: dict[tuple[str, str], list[tuple[float, tuple[float, ...]]]] = {}
    row: tuple[float, ...]
    wanted = {"truth/state", "station", "mocap/pose"}
    for m in messages:
        parts = m.topic.split("/", 2)
        if len(parts) != 3 or parts[2] not in wanted or parts[1] not in vehicles:
            continue
        t, d = m.log_time_ns / 1e9, m.data
        if parts[2] == "truth/state":
            row = xyz(d["position"]) + xyz(d["velocity"])
        elif parts[2] == "station":
            row = xyz(d["position_estimate"]) + xyz(d["velocity_estimate"])
        else:
            stamp = timestamp_s(d.get("timestamp"))  # its capture time on the station's clock
            t, row = (t if stamp is None else stamp), xyz(d["pose"]["position"])
        cols.setdefault((parts[1], parts[2]), []).append((t, row))
    out: dict[str, Tracks] = {}
    for name in vehicles:
        truth, est = cols.get((name, "truth/state")), cols.get((name, "station"))
        if not truth or not est:
            continue
        tt = [r[0] for r in truth]
        tp = Series.of(tt, [r[1][:3] for r in truth])
        tv = Series.of(tt, [r[1][3:] for r in truth])
        te = [r[0] for r in est]
        rx = cols.get((name, "mocap/pose"))
        offset = None
        if rx and estimate_offset:
            offset = clock_offset(tp, Series.of([r[0] for r in rx], [r[1] for r in rx]))
        d_s = offset or 0.0
        out[name] = Tracks(
            tp.shifted(d_s),
            tv.shifted(d_s),
            Series.of(te, [r[1][:3] for r in est]),
            Series.of(te, [r[1][3:] for r in est]),
            d_s,
        )
    return out


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def truth_check(tracks: Tracks, t: float, window_s: float = WINDOW_S) -> TruthCheck:
    """The snapshot's TruthCheck at log time t (station clock)."""
    n = tracks.numbers(t, window_s)
    p, v = n.position, n.velocity
    return TruthCheck(
        position_error_m=n.position_error_m,
        velocity_error_m_s=n.velocity_error_m_s,
        lag_s=p.lag_s,
        window_s=window_s,
        rms_position_m=_finite(p.rms),
        rms_velocity_m_s=_finite(v.rms),
        velocity_lag_s=v.lag_s,
        clock_offset_s=tracks.clock_offset_s,
    )
