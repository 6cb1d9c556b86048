"""Folding logged messages into the TUI's views, pure: the replay's half of `Snapshot`.

`fold(v, stream, d)` updates one vehicle's fields (a plain dict) with one message of its
`/VEH/<stream>` topic; `vehicle_view(name, v, t_log, check)` turns those fields into the
`VehicleView` the runtime would have shown, with the gain schedule in force
(`schedule_view`, its stages from the catalogue). `Timeline` (replay.py) keeps the fields and
decides which messages to fold; `replay_tracks` reads the same messages for the truth check.
"""

from __future__ import annotations

from typing import Any

from groundstation.bus import LinkView, ScheduleView, TruthCheck, VehicleView
from groundstation.control.pd import PDGains
from groundstation.control.schedule import GainSchedule, Stage
from groundstation.scenarios.catalogue import SCHEDULES
from groundstation.scenarios.runner import view_of


def xyz(d: Any) -> tuple[float, float, float]:
    return (float(d["x"]), float(d["y"]), float(d["z"]))


def fold(v: dict[str, Any], stream: str, d: dict[str, Any]) -> None:
    """Update one vehicle's view fields with one message of `stream`."""
    if stream == "truth/state":
        v["position"], v["velocity"] = xyz(d["position"]), xyz(d["velocity"])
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
        v["position_sp"] = xyz(d["position_setpoint"])
        v["yaw_sp"] = float(d.get("yaw_setpoint") or 0.0)
        v["position_estimate"] = xyz(d["position_estimate"])
        v["velocity_estimate"] = xyz(d["velocity_estimate"])
        if "truth" not in v:  # the truth's velocity when there is one, else the estimate
            v["velocity"] = v["velocity_estimate"]
    elif stream == "setpoint":
        v["attitude_cmd"] = (float(d["roll"]), float(d["pitch"]), float(d["yaw"]))
        v["thrust_cmd_us"] = float(d["thrust_us"])
    elif stream == "hl_command":  # the lockstep log's high-level controller output
        v["position_sp"] = xyz(d["position_setpoint"])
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


def schedule_view(v: dict[str, Any], t_log: float | None) -> ScheduleView | None:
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


def vehicle_view(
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
        schedule=schedule_view(v, t_log),
        truth_check=check,
    )
