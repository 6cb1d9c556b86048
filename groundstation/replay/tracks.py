"""The station's estimates against the emulator's truth, from logged messages. Pure.

`vehicle_series` gathers what logged messages hold of each vehicle's motion as `truth.Series`:
the truth (`/VEH/truth/state`), the station's estimates (`/VEH/station`) and the motion capture
it received (`/VEH/mocap/pose`). `truth_tracks` pairs, per vehicle with both, truth and
estimates into `truth.Tracks`, moving the truth onto the station's clock by
`truth.clock_offset` when the logs did not align their clocks themselves; `truth_check` turns a
vehicle's tracks into the `TruthCheck` a snapshot carries.
Reading and merging the files is `replay.merged_messages`'s (I/O), not this module's.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from groundstation.bus import TruthCheck
from groundstation.mcaplog.payloads import timestamp_s
from groundstation.mcaplog.reader import LoggedMessage
from groundstation.replay.fold import xyz
from groundstation.replay.truth import WINDOW_S, Series, Tracks, clock_offset


@dataclass(frozen=True)
class VehicleSeries:
    """What a log holds of one vehicle's motion, each a `Series` or None (not logged): the
    truth (`truth/state`, log times), the station's estimates (`station`, log times) and what
    the station received from motion capture (`mocap/pose`, at its capture stamps)."""

    truth_p: Series | None = None
    truth_v: Series | None = None
    est_p: Series | None = None
    est_v: Series | None = None
    mocap_p: Series | None = None


_Rows = list[tuple[float, tuple[float, ...]]]  # (time [s], a row of values) of one stream


def _series(rows: _Rows | None, k: int) -> Series | None:
    """The 3-vector at columns k..k+2 of `rows`; None without rows."""
    return None if not rows else Series.of([r[0] for r in rows], [r[1][k : k + 3] for r in rows])


def vehicle_series(
    messages: Iterable[LoggedMessage], vehicles: Sequence[str]
) -> dict[str, VehicleSeries]:
    """Per vehicle of `vehicles` with any of them in `messages`: its series (`VehicleSeries`).
    The messages may come from one log or several (an emulator's truth, the station's rest)."""
    cols: dict[tuple[str, str], _Rows] = {}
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

    out: dict[str, VehicleSeries] = {}
    for name in vehicles:
        truth, est = cols.get((name, "truth/state")), cols.get((name, "station"))
        rx = cols.get((name, "mocap/pose"))
        if truth or est or rx:
            out[name] = VehicleSeries(
                _series(truth, 0),
                _series(truth, 3),
                _series(est, 0),
                _series(est, 3),
                _series(rx, 0),
            )
    return out


def truth_tracks(
    messages: Iterable[LoggedMessage], vehicles: Sequence[str], estimate_offset: bool = True
) -> dict[str, Tracks]:
    """Per vehicle with both truth (`truth/state`) and estimates (`station`): the series, and
    with ``estimate_offset`` (logs without a clock origin) the truth moved onto the station's
    clock by the offset that makes it meet what the station received (`mocap/pose`; 0 without
    one, or when the vehicle never moved). With the clocks aligned by the logs themselves the
    lag then includes the transport delay from the emulator to the station."""
    out: dict[str, Tracks] = {}
    for name, s in vehicle_series(messages, vehicles).items():
        tp, tv, ep, ev = s.truth_p, s.truth_v, s.est_p, s.est_v
        if tp is None or tv is None or ep is None or ev is None:
            continue
        offset = None
        if s.mocap_p is not None and estimate_offset:
            offset = clock_offset(tp, s.mocap_p)
        d_s = offset or 0.0
        out[name] = Tracks(tp.shifted(d_s), tv.shifted(d_s), ep, ev, d_s)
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
