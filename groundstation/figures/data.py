"""From a log to figure data: panels of time series per kind (position, attitude, link, motors).

Pure: decoded messages in, `Panel`s out; `plots.plot_panels` draws them. Each kind reads the
streams either program writes (the emulator's truth/imu/motors, the ground station's
mocap/station/setpoint/autopilot telemetry/link), so a figure works on either log.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from groundstation.mcaplog.reader import LoggedMessage
from groundstation.mcaplog.topics import EVENTS_TOPIC

KINDS = ("position", "attitude", "link", "motors")


@dataclass
class Line:
    label: str
    t: np.ndarray  # [s]
    y: np.ndarray
    dashed: bool = False  # set points / commands


@dataclass
class Panel:
    ylabel: str
    lines: list[Line] = field(default_factory=list)


@dataclass
class RunData:
    """One log's messages grouped by topic, and its events."""

    name: str
    topics: dict[str, list[LoggedMessage]]
    events: list[tuple[float, str]]

    @property
    def vehicles(self) -> list[str]:
        return sorted(
            {t.split("/")[1] for t in self.topics if t.count("/") >= 2} - {"runtime", "scenario"}
        )


def run_data(name: str, messages: Iterable[LoggedMessage], shift_ns: int = 0) -> RunData:
    """One log's messages by topic; ``shift_ns`` is added to every log time (to put several
    logs on one clock: `mcaplog.clock.clock_shifts`)."""
    topics: dict[str, list[LoggedMessage]] = defaultdict(list)
    if shift_ns:
        messages = (replace(m, log_time_ns=m.log_time_ns + shift_ns) for m in messages)
    for m in messages:
        topics[m.topic].append(m)
    events = [(m.log_time_ns / 1e9, str(m.data.get("message", ""))) for m in topics[EVENTS_TOPIC]]
    return RunData(name, dict(topics), events)


def _series(msgs: Sequence[LoggedMessage], get: Any) -> tuple[np.ndarray, np.ndarray]:
    t, y = [], []
    for m in msgs:
        try:
            v = get(m.data)
        except (KeyError, IndexError, TypeError):
            continue
        if v is None:
            continue
        t.append(m.log_time_ns / 1e9)
        y.append(v)
    return np.asarray(t, dtype=float), np.asarray(y, dtype=float)


def _vec(key: str) -> Any:
    return lambda d: [d[key]["x"], d[key]["y"], d[key]["z"]]


def _add(panels: Sequence[Panel], label: str, t: np.ndarray, y: np.ndarray, dashed: bool) -> None:
    if len(t) == 0:
        return
    y2 = y.reshape(len(t), -1)
    for k, p in enumerate(panels):
        if k < y2.shape[1]:
            p.lines.append(Line(label, t, y2[:, k], dashed))


def panels(kind: str, run: RunData, vehicle: str, prefix: str = "") -> list[Panel]:
    """The panels of figure `kind` for one vehicle of one run (labels start with `prefix`)."""
    tp = run.topics
    v = f"/{vehicle}/"
    pre = f"{prefix}{vehicle}"

    def msgs(stream: str) -> list[LoggedMessage]:
        return tp.get(v + stream, [])

    if kind == "position":
        ps = [Panel("x [m]"), Panel("y [m]"), Panel("z [m]")]
        if msgs("truth/state"):
            _add(ps, f"{pre} truth", *_series(msgs("truth/state"), _vec("position")), False)
        elif msgs("mocap/pose"):
            get = lambda d: [d["pose"]["position"][a] for a in "xyz"]  # noqa: E731
            _add(ps, f"{pre} mocap", *_series(msgs("mocap/pose"), get), False)
        src = msgs("station") or msgs("hl_command")
        _add(ps, f"{pre} set point", *_series(src, _vec("position_setpoint")), True)
        return ps
    if kind == "attitude":
        ps = [Panel("roll [deg]"), Panel("pitch [deg]"), Panel("yaw [deg]")]
        deg = np.degrees
        if msgs("imu"):
            t, y = _series(msgs("imu"), lambda d: [d["roll"], d["pitch"], d["yaw"]])
            _add(ps, f"{pre} measured (IMU)", t, deg(y), False)
        else:
            t, y = _series(msgs("autopilot"), lambda d: d["attitude"][:3])
            _add(ps, f"{pre} measured (telemetry)", t, deg(y), False)
        t, y = _series(msgs("setpoint"), lambda d: [d["roll"], d["pitch"], d["yaw"]])
        _add(ps, f"{pre} commanded", t, deg(y), True)
        return ps
    if kind == "link":
        rate, loss, lat = Panel("rate [B/s]"), Panel("errors / lost"), Panel("latency [ms]")
        link = msgs("link")
        if link and "rx_bytes_per_s" in link[0].data:  # the ground station's view
            _add([rate], f"{pre} rx", *_series(link, lambda d: d["rx_bytes_per_s"]), False)
            _add([rate], f"{pre} tx", *_series(link, lambda d: d["tx_bytes_per_s"]), True)
            _add([lat], f"{pre} p50", *_series(link, lambda d: 1e3 * d["latency_s"]), False)
        elif link:  # the emulator's counters: rates from differences
            t, y = _series(link, lambda d: [d["bytes_rx"], d["bytes_tx"]])
            if len(t) > 1:
                r = np.diff(y, axis=0) / np.diff(t)[:, None]
                _add([rate], f"{pre} uplink delivered", t[1:], r[:, 0], False)
                _add([rate], f"{pre} downlink sent", t[1:], r[:, 1], True)
            get = lambda d: 1e3 * d["uplink_latency_mean_s"]  # noqa: E731
            _add([lat], f"{pre} uplink mean", *_series(link, get), False)
            get = lambda d: d["uplink_lost_bytes"]  # noqa: E731
            _add([loss], f"{pre} uplink lost bytes", *_series(link, get), True)
        _add([loss], f"{pre} frames bad", *_series(link, lambda d: d["frames_bad"]), False)
        return [rate, loss, lat]
    if kind == "motors":
        src = msgs("motors") or msgs("autopilot")
        t, y = _series(src, lambda d: d["pulses_us"][:4])
        n = y.shape[1] if y.ndim == 2 else 0
        ps = [Panel(f"motor {i + 1} [µs]") for i in range(n)]
        _add(ps, f"{pre}", t, y, False)
        return ps
    raise ValueError(f"unknown plot kind {kind!r}: choose one of {', '.join(KINDS)}")


def figure_panels(
    kind: str, runs: Sequence[RunData], vehicles: Sequence[str] | None = None
) -> list[Panel]:
    """All runs (overlaid) and vehicles in one set of panels."""
    out: list[Panel] = []
    for run in runs:
        prefix = f"{run.name}: " if len(runs) > 1 else ""
        for veh in vehicles or run.vehicles:
            for i, p in enumerate(panels(kind, run, veh, prefix)):
                if i >= len(out):
                    out.append(Panel(p.ylabel))
                out[i].lines.extend(p.lines)
    return out


def all_events(runs: Sequence[RunData]) -> list[tuple[float, str]]:
    prefix = len(runs) > 1
    return [(t, f"{r.name}: {m}" if prefix else m) for r in runs for t, m in r.events]
