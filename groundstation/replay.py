"""Replay MCAP logs in the TUI: a `RuntimeClient` whose Snapshots come from logs, not links.

`Timeline` (pure) merges the messages of several files (the ground station's and the
emulator's) onto one time axis and folds them into per-vehicle state; `state_at(t)` gives the
`Snapshot` the runtime would have shown at log time t. `ReplayClient` is the thin shell: a
replay clock (play/pause, speed 0.1×–50×, seek, jump to the next event) read from an injected
wall clock; `poll()` returns the Snapshot at the replay time and the events passed since the
last poll. UI requests are refused (a replay cannot fly anything), politely.

With an emulator log (truth) beside a station log (estimates), each vehicle's view also carries
a `TruthCheck`: the station's estimate against the truth and its lag (`replay_truth`). The
arrays are built once when the Timeline loads; a snapshot then costs O(window).
"""

from __future__ import annotations

import bisect
import math
import re
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from groundstation.bus import (
    EventRecord,
    LinkView,
    RequestResult,
    RuntimeClient,
    ScheduleView,
    Snapshot,
    TruthCheck,
    UiRequest,
    VehicleView,
)
from groundstation.control.pd import PDGains
from groundstation.control.schedule import GainSchedule, Stage
from groundstation.mcaplog import EVENTS_TOPIC, LoggedMessage, read_messages
from groundstation.mcaplog.clock import read_clock
from groundstation.replay_truth import WINDOW_S, Series, Tracks, clock_offset
from groundstation.scenarios.catalogue import SCHEDULES
from groundstation.scenarios.runner import view_of

SPEED_MIN, SPEED_MAX = 0.1, 50.0
_LEVELS = {0: "info", 1: "info", 2: "info", 3: "warning", 4: "error", 5: "error"}
# the lockstep emulator has no /station topic: the station's mode comes from its events
_MODE_EVENT = re.compile(r"^(\S+): mode (\S+) -> (\S+)")


def _xyz(d: Any) -> tuple[float, float, float]:
    return (float(d["x"]), float(d["y"]), float(d["z"]))


@dataclass
class _Vehicle:
    fields: dict[str, Any] = field(default_factory=dict)


def _fold(v: dict[str, Any], stream: str, d: dict[str, Any]) -> None:
    """Update one vehicle's view fields with one message of `stream`."""
    if stream == "truth/state":
        v["position"], v["velocity"] = _xyz(d["position"]), _xyz(d["velocity"])
        v["yaw"] = float(d["euler"]["yaw"])
    elif stream == "mocap/pose" and "truth" not in v:
        p = d["pose"]["position"]
        v["position"] = (float(p["x"]), float(p["y"]), float(p["z"]))
    elif stream == "station":
        v["station_mode"] = str(d["mode"])
        stage = d.get("gain_stage")
        if stage != v.get("gain_stage"):
            v["gain_stage"], v["stage_since"] = stage, v.get("_t")
        if isinstance(d.get("gains"), dict):
            v["gains"] = d["gains"]
        v["position_sp"] = _xyz(d["position_setpoint"])
        v["yaw_sp"] = float(d.get("yaw_setpoint") or 0.0)
        v["position_estimate"] = _xyz(d["position_estimate"])
        v["velocity_estimate"] = _xyz(d["velocity_estimate"])
        if "truth" not in v:  # the truth's velocity when there is one, else the estimate
            v["velocity"] = v["velocity_estimate"]
    elif stream == "setpoint":
        v["attitude_cmd"] = (float(d["roll"]), float(d["pitch"]), float(d["yaw"]))
        v["thrust_cmd_us"] = float(d["thrust_us"])
    elif stream == "hl_command":  # the lockstep log's high-level controller output
        v["position_sp"] = _xyz(d["position_setpoint"])
        v["thrust_cmd_n"] = float(d["thrust_n"])
        v["saturated"] = any(bool(x) for x in (d.get("saturated") or {}).values())
    elif stream == "autopilot":
        v["vehicle_mode"] = d.get("mode")
        v["led_on"] = d.get("led_on")
        v["calibration_remaining_s"] = d.get("calibration_remaining_s")
        v["armed"] = d.get("armed")
        fs = d.get("failsafe_stage")
        v["failsafe"] = None if fs is None else str(fs)
        if "attitude" in d:
            v["attitude_reported"] = tuple(float(x) for x in d["attitude"])
        if "pulses_us" in d:
            v["pulses_us"] = tuple(float(x) for x in d["pulses_us"])
    elif stream == "motors":
        v["pulses_us"] = tuple(float(x) for x in d["pulses_us"])
    elif stream == "link":
        v["link"] = d


def _schedule(v: dict[str, Any], t_log: float | None) -> ScheduleView | None:
    """The gain schedule in force, from the station records (stages from the catalogue)."""
    stage_path = v.get("gain_stage")
    if not stage_path or "/" not in stage_path:
        return None
    name, stage = stage_path.split("/", 1)
    catalogued = {s.name: s for s in SCHEDULES}.get(name)
    default = None
    if catalogued is not None and stage in [s.name for s in catalogued.stages]:
        default = catalogued.stages[catalogued.index(stage)].gains
    g = v.get("gains")
    if isinstance(g, dict) and "kp" in g and "kd" in g:  # the logged gains, valid when written
        gains = PDGains(kp=tuple(g["kp"]), kd=tuple(g["kd"]))
    else:
        gains = default or PDGains.uniform(0.0, 0.0)
    schedule = (
        catalogued
        if default is not None and catalogued is not None
        else (
            GainSchedule(name, (Stage(stage, gains),))  # not in the catalogue
        )
    )
    since = v.get("stage_since")
    in_stage = 0.0 if t_log is None or since is None else max(0.0, t_log - since)
    return view_of(schedule, schedule.index(stage), in_stage, gains)


def _stamp(d: dict[str, Any], t_log: float) -> float:
    """A mocap pose's capture time on the station's clock (its header), else its log time."""
    ts = d.get("timestamp")
    if isinstance(ts, dict) and "sec" in ts:
        return float(ts["sec"]) + float(ts.get("nsec", 0)) * 1e-9
    return t_log


def merged_messages(
    paths: Sequence[str | Path], topics: Callable[[Path], Sequence[str] | None] | None = None
) -> tuple[list[LoggedMessage], bool]:
    """The messages of several logs on one clock, and whether their clocks were aligned: each
    log that records its clock's origin (`mcaplog.clock`: the runtime's and `firmware-emu
    serve`'s do) is moved onto the first such log's clock; others (lockstep, older logs) are
    taken as they are. ``topics(path)``: which topics to read of each (None: all)."""
    msgs: list[LoggedMessage] = []
    origins = [read_clock(p) for p in paths]
    ref = next((o for o in origins if o is not None), None)
    for p, origin in zip(paths, origins, strict=True):
        shift = 0 if origin is None or ref is None else origin.shift_ns(ref)
        got = read_messages(p, None if topics is None else topics(Path(p)))
        if shift:
            got = [replace(m, log_time_ns=m.log_time_ns + shift) for m in got]
        msgs.extend(got)
    return msgs, sum(o is not None for o in origins) >= 2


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
            row = _xyz(d["position"]) + _xyz(d["velocity"])
        elif parts[2] == "station":
            row = _xyz(d["position_estimate"]) + _xyz(d["velocity_estimate"])
        else:
            t, row = _stamp(d, t), _xyz(d["pose"]["position"])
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


def _view(
    name: str, v: dict[str, Any], t_log: float | None = None, check: TruthCheck | None = None
) -> VehicleView:
    ln = v.get("link", {})
    link = LinkView(
        url=str(ln.get("url", "replay")),
        state=str(ln.get("state", "connected")),
        protocol=str(ln.get("protocol", "v2")),
        rx_frames_per_s=float(ln.get("rx_frames_per_s", 0.0)),
        tx_frames_per_s=float(ln.get("tx_frames_per_s", 0.0)),
        bad_frames=int(ln.get("frames_bad", 0)),
        vehicle_bad_frames=None,
        latency_p50_s=ln.get("latency_s"),
        latency_p99_s=ln.get("latency_p99_s"),
        rx_bytes_per_s=float(ln.get("rx_bytes_per_s", 0.0)),
        tx_bytes_per_s=float(ln.get("tx_bytes_per_s", 0.0)),
        budget_bytes_per_s=1920.0,
    )
    return VehicleView(
        name=name,
        station_mode=str(v.get("station_mode", "idle")),
        link=link,
        vehicle_mode=v.get("vehicle_mode"),
        led_on=v.get("led_on"),
        calibration_remaining_s=v.get("calibration_remaining_s"),
        armed=v.get("armed"),
        failsafe=v.get("failsafe"),
        attitude_reported=v.get("attitude_reported"),
        pulses_us=v.get("pulses_us"),
        telemetry_age_s=None,
        position=v.get("position"),
        velocity=v.get("velocity"),
        yaw=v.get("yaw"),
        position_sp=v.get("position_sp", (0.0, 0.0, 0.0)),
        yaw_sp=float(v.get("yaw_sp", 0.0)),
        attitude_cmd=v.get("attitude_cmd"),
        thrust_cmd_n=v.get("thrust_cmd_n"),
        thrust_cmd_us=v.get("thrust_cmd_us"),
        saturated=bool(v.get("saturated", False)),
        schedule=_schedule(v, t_log),
        truth_check=check,
    )


class Timeline:
    """Messages of several logs merged by log time; state at any time by folding."""

    def __init__(
        self, messages: Iterable[LoggedMessage], name: str = "replay", clocks_aligned: bool = False
    ) -> None:
        self.messages = sorted(messages, key=lambda m: m.log_time_ns)
        self.times = [m.log_time_ns / 1e9 for m in self.messages]
        self.name = name
        self.t0 = self.times[0] if self.times else 0.0
        self.t_end = self.times[-1] if self.times else 0.0
        self.events = [(m.log_time_ns / 1e9, m) for m in self.messages if m.topic == EVENTS_TOPIC]
        self.vehicles = sorted(
            {m.topic.split("/")[1] for m in self.messages if m.topic.count("/") >= 2}
            - {"runtime", "scenario"}
        )
        self._cache: tuple[int, dict[str, dict[str, Any]]] = (0, {})
        # estimate vs truth, if both (the clocks' offset estimated unless the logs gave it)
        self.tracks = truth_tracks(self.messages, self.vehicles, not clocks_aligned)
        self._checks: tuple[float, dict[str, TruthCheck]] = (float("nan"), {})

    @classmethod
    def from_files(cls, paths: Sequence[str | Path]) -> Timeline:
        """The logs merged on one clock (`merged_messages`)."""
        msgs, aligned = merged_messages(paths)
        return cls(msgs, ", ".join(Path(p).name for p in paths), clocks_aligned=aligned)

    def _state(self, t: float) -> dict[str, dict[str, Any]]:
        k = bisect.bisect_right(self.times, t)
        start, cached = self._cache
        if k < start:  # went back: fold from the beginning
            start, cached = 0, {}
        state = {n: dict(v) for n, v in cached.items()}
        for m in self.messages[start:k]:
            if m.topic == EVENTS_TOPIC:
                mode = _MODE_EVENT.match(str(m.data.get("message", "")))
                if mode and mode.group(1) in self.vehicles:
                    state.setdefault(mode.group(1), {})["station_mode"] = mode.group(3)
                continue
            parts = m.topic.split("/", 2)
            if len(parts) == 3 and parts[1] in self.vehicles:
                v = state.setdefault(parts[1], {})
                if parts[2] == "truth/state":
                    v["truth"] = True
                v["_t"] = m.log_time_ns / 1e9
                _fold(v, parts[2], m.data)
        self._cache = (k, state)
        return state

    def truth_checks(self, t: float) -> dict[str, TruthCheck]:
        """Each vehicle's TruthCheck at log time t (the last answer kept: a paused replay)."""
        t_done, checks = self._checks
        if t != t_done:
            checks = {n: truth_check(tr, t) for n, tr in self.tracks.items()}
            self._checks = (t, checks)
        return checks

    def snapshot(self, t: float) -> Snapshot:
        state = self._state(t)
        checks = self.truth_checks(t)
        views = tuple(_view(n, state.get(n, {}), t, checks.get(n)) for n in self.vehicles)
        return Snapshot(t=t - self.t0, vehicles=views, hl_rate_hz=20.0, log_path=self.name)

    def events_between(self, t_a: float, t_b: float) -> list[EventRecord]:
        out = []
        for te, m in self.events:
            if t_a < te <= t_b:
                level = _LEVELS.get(int(m.data.get("level", 2)), "info")
                out.append(EventRecord(te - self.t0, level, str(m.data.get("message", ""))))
        return out

    def next_event(self, t: float) -> float | None:
        return next((te for te, _ in self.events if te > t + 1e-9), None)


class ReplayClient(RuntimeClient):
    """The TUI's handle on a replay: a replay clock over a `Timeline`."""

    def __init__(self, timeline: Timeline, clock: Callable[[], float] = time.monotonic) -> None:
        self.timeline = timeline
        self._clock = clock
        self.t = timeline.t0  # replay time (log time) [s]
        self.speed = 1.0
        self.playing = True
        self._wall = clock()
        self._emitted_t = timeline.t0 - 1e-9
        self._replies: list[RequestResult] = []

    def _advance(self) -> None:
        now = self._clock()
        if self.playing:
            self.t = min(self.timeline.t_end, self.t + (now - self._wall) * self.speed)
        self._wall = now

    def play(self, playing: bool = True) -> None:
        self._advance()
        self.playing = playing

    def toggle(self) -> None:
        self.play(not self.playing)

    def set_speed(self, speed: float) -> None:
        self._advance()
        self.speed = min(SPEED_MAX, max(SPEED_MIN, speed))

    def seek(self, t_rel: float) -> None:
        """Jump to `t_rel` seconds after the start of the log."""
        self._advance()
        self.t = min(self.timeline.t_end, max(self.timeline.t0, self.timeline.t0 + t_rel))
        self._emitted_t = self.t

    def next_event(self) -> bool:
        te = self.timeline.next_event(self.t)
        if te is None:
            return False
        self._advance()
        self._emitted_t = te - 1e-9  # emit that event
        self.t = te
        return True

    def send(self, request: UiRequest) -> None:
        self._replies.append(RequestResult(request, False, "replay: logs cannot be commanded"))

    def poll(self) -> list[Snapshot | EventRecord | RequestResult]:
        self._advance()
        items: list[Snapshot | EventRecord | RequestResult] = []
        items.extend(self.timeline.events_between(self._emitted_t, self.t))
        self._emitted_t = max(self._emitted_t, self.t)
        items.extend(self._replies)
        self._replies.clear()
        items.append(self.timeline.snapshot(self.t))
        return items

    def close(self) -> None:
        pass


__all__ = [
    "SPEED_MAX",
    "SPEED_MIN",
    "ReplayClient",
    "Timeline",
    "merged_messages",
    "truth_check",
    "truth_tracks",
]
