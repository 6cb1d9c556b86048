"""A Foxglove layout for quadlink's logs: `groundstation log layout` writes it, and the one for
two vehicles ships as `foxglove_layout.json` beside this file.

Foxglove's layout format (what its "Import from file…" reads): ``configById`` (panel id
``Type!suffix`` → that panel's settings), ``layout`` (a mosaic tree: ``first``/``second``
panel ids or subtrees, ``direction`` row|column, ``splitPercentage``), ``globalVariables``,
``userNodes``, ``playbackConfig``. Panels: a 3D panel following the first vehicle's truth frame
(transforms and scene of `mcaplog.scene`), per vehicle a position plot (truth, estimate and set
point, x y z) and an attitude plot (commanded against reported), the link's statistics, and
the events (`/events`, foxglove.Log) in a Log panel. Message paths use Foxglove's syntax
(``/topic.field.sub``, ``[i]`` for array elements).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from groundstation.mcaplog.scene import truth_frame
from groundstation.mcaplog.topics import EVENTS_TOPIC, VehicleTopics

SHIPPED = Path(__file__).with_name("foxglove_layout.json")


def _path(value: str, label: str) -> dict[str, Any]:
    return {"value": value, "enabled": True, "timestampMethod": "receiveTime", "label": label}


def _plot(title: str, paths: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "foxglovePanelTitle": title,
        "paths": paths,
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "isSynced": True,
        "xAxisVal": "timestamp",
    }


def _three_d(vehicles: Sequence[str]) -> dict[str, Any]:
    topics: dict[str, Any] = {}
    for v in vehicles:
        tp = VehicleTopics.of(v)
        for t in (tp.scene_body, tp.scene_setpoint, tp.truth_pose, tp.mocap_pose):
            topics[t] = {"visible": t not in (tp.truth_pose, tp.mocap_pose)}
    return {
        "foxglovePanelTitle": "3D: vehicles (truth blue, estimate orange, set point green)",
        "followTf": truth_frame(vehicles[0]) if vehicles else "world",
        "followMode": "follow-position",
        "scene": {"transforms": {"showLabel": True, "axisScale": 0.5}},
        "cameraState": {
            "distance": 4.0,
            "perspective": True,
            "phi": 55.0,
            "thetaOffset": 30.0,
            "target": [0, 0, 0],
            "targetOffset": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.01,
            "far": 500,
        },
        "transforms": {},
        "topics": topics,
        "layers": {
            "grid": {
                "visible": True,
                "layerId": "foxglove.Grid",
                "frameLocked": True,
                "label": "Grid (world, 1 m)",
                "instanceId": "grid",
                "frameId": "world",
                "size": 10,
                "divisions": 10,
                "lineWidth": 1,
                "color": "#248eff80",
                "position": [0, 0, 0],
                "rotation": [0, 0, 0],
                "order": 1,
            },
        },
    }


def foxglove_layout(vehicles: Sequence[str] = ("quad1", "quad2")) -> dict[str, Any]:
    """The layout for logs of `vehicles` (either program's, or both opened together)."""
    config: dict[str, Any] = {"3D!quadlink": _three_d(vehicles)}
    columns: list[str] = []
    for v in vehicles:
        tp = VehicleTopics.of(v)
        pos, att, link = f"Plot!{v}-position", f"Plot!{v}-attitude", f"Plot!{v}-link"
        paths = []
        for ax in "xyz":
            paths += [
                _path(f"{tp.truth_state}.position.{ax}", f"{ax} truth"),
                _path(f"{tp.station}.position_estimate.{ax}", f"{ax} estimate"),
                _path(f"{tp.station}.position_setpoint.{ax}", f"{ax} set point"),
            ]
        config[pos] = _plot(f"{v}: position against set point [m]", paths)
        paths = []
        for i, a in enumerate(("roll", "pitch")):
            paths += [
                _path(f"{tp.hl_command}.{a}", f"{a} commanded (body)"),
                _path(f"{tp.truth_state}.euler.{a}", f"{a} truth"),
                _path(f"{tp.imu}.{a}", f"{a} IMU (IMU frame)"),
                _path(f"{tp.autopilot}.attitude[{i}]", f"{a} telemetry"),
            ]
        config[att] = _plot(f"{v}: attitude commanded against reported [rad]", paths)
        config[link] = _plot(f"{v}: link", [
            _path(f"{tp.link}.latency_s", "latency p50 [s]"),
            _path(f"{tp.link}.latency_p99_s", "latency p99 [s]"),
            _path(f"{tp.link}.frames_bad", "frames bad"),
            _path(f"{tp.link}.uplink_latency_mean_s", "uplink latency (emulator) [s]"),
        ])  # fmt: skip
        columns.append(_column([pos, att, link]))
    config["Log!events"] = {"foxglovePanelTitle": "events", "searchTerms": [], "minLogLevel": 1,
                            "topicToRender": EVENTS_TOPIC}  # fmt: skip
    left = {"first": "3D!quadlink", "second": "Log!events", "direction": "column",
            "splitPercentage": 70}  # fmt: skip
    right: Any = columns[0] if len(columns) == 1 else _row(columns)
    layout: Any = left if not columns else {"first": left, "second": right, "direction": "row",
                                            "splitPercentage": 40}  # fmt: skip
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": layout,
    }


def _column(ids: Sequence[Any]) -> Any:
    """A mosaic column of `ids`, equal heights."""
    if len(ids) == 1:
        return ids[0]
    return {"first": ids[0], "second": _column(ids[1:]), "direction": "column",
            "splitPercentage": 100 / len(ids)}  # fmt: skip


def _row(items: Sequence[Any]) -> Any:
    if len(items) == 1:
        return items[0]
    return {"first": items[0], "second": _row(items[1:]), "direction": "row",
            "splitPercentage": 100 / len(items)}  # fmt: skip


def layout_text(vehicles: Sequence[str] = ("quad1", "quad2")) -> str:
    """The layout as the JSON text of a file (what ships as `foxglove_layout.json`)."""
    return json.dumps(foxglove_layout(vehicles), indent=2, ensure_ascii=False) + "\n"
