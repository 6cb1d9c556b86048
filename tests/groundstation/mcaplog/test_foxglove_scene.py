"""Foxglove without setup: frame transforms, the vehicles' bodies and set points, the layout.

Foxglove's FrameTransform convention, checked here (`test_frame_transform_is_parent_to_child`):
its published schema (foxglove-sdk schemas/jsonschema/FrameTransform.json) says the transform
"defines the position and orientation of a child frame within a parent frame" and that the
translation is "the position of the child frame's origin in the parent frame", with examples:
translation (1, 0, 0), identity rotation: the child's origin is the parent's (1, 0, 0); and
translation (1, 2, 0) with 90° about z gives the parent's (-1, 3, 0) (the text says for the
child's point (1, 0, 0), which would give (1, 3, 0); (-1, 3, 0) is the child's (1, 2, 0): a slip
in the example, the rule p_parent = R(rotation) p_child + translation stands either way). A
vehicle's pose in `world` (position, body → world rotation) is therefore the transform parent
`world` → child `<vehicle>/truth`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest

from groundstation.mcaplog.layout import SHIPPED, foxglove_layout, layout_text
from groundstation.mcaplog.payloads import pose_in_frame
from groundstation.mcaplog.reader import read_messages
from groundstation.mcaplog.scene import (
    BodyGeometry,
    body_scene,
    frame_transform,
    frame_transform_from_pose,
    setpoint_scene,
)
from groundstation.mcaplog.schemas.registry import SCHEMAS, schema_bytes
from groundstation.mcaplog.topics import VEHICLE_STREAMS

# The required fields of Foxglove's published JSON Schemas (foxglove-sdk schemas/jsonschema/).
FOXGLOVE_REQUIRED: dict[str, list[str]] = {
    "FrameTransform": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
    "SceneUpdate": ["deletions", "entities"],
    "SceneEntity": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata",
                    "arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                    "models"],
    "CubePrimitive": ["pose", "size", "color"],
    "SpherePrimitive": ["pose", "size", "color"],
    "CylinderPrimitive": ["pose", "size", "bottom_scale", "top_scale", "color"],
    "TextPrimitive": ["pose", "billboard", "font_size", "scale_invariant", "color", "text"],
    "SceneEntityDeletion": ["timestamp", "type", "id"],
}  # fmt: skip
V = jsonschema.Draft202012Validator


def _validate(payload: Any, name: str) -> None:
    schema = json.loads(schema_bytes(name))
    V.check_schema(schema)
    jsonschema.validate(json.loads(json.dumps(payload)), schema, cls=V)


def test_schemas_carry_foxglove_names_and_required_fields() -> None:
    ft = SCHEMAS["foxglove.FrameTransform"]
    assert ft["title"] == "foxglove.FrameTransform"
    assert set(FOXGLOVE_REQUIRED["FrameTransform"]) <= set(ft["required"])
    su = SCHEMAS["foxglove.SceneUpdate"]
    assert set(FOXGLOVE_REQUIRED["SceneUpdate"]) <= set(su["required"])
    entity = su["properties"]["entities"]["items"]
    assert entity["title"] == "foxglove.SceneEntity"
    assert set(FOXGLOVE_REQUIRED["SceneEntity"]) <= set(entity["required"])
    for prim, key in (("CubePrimitive", "cubes"), ("SpherePrimitive", "spheres"),
                      ("CylinderPrimitive", "cylinders"), ("TextPrimitive", "texts")):  # fmt: skip
        items = entity["properties"][key]["items"]
        assert items["title"] == f"foxglove.{prim}"
        assert set(FOXGLOVE_REQUIRED[prim]) <= set(items["required"]), prim
    deletion = su["properties"]["deletions"]["items"]
    assert set(FOXGLOVE_REQUIRED["SceneEntityDeletion"]) <= set(deletion["required"])
    for stream in ("tf/truth", "tf/estimate"):
        assert VEHICLE_STREAMS[stream] == "foxglove.FrameTransform"
    for stream in ("scene/body", "scene/setpoint"):
        assert VEHICLE_STREAMS[stream] == "foxglove.SceneUpdate"


def _rotate(q: dict[str, float], p: np.ndarray) -> np.ndarray:
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip
    return r @ p


def test_frame_transform_is_parent_to_child() -> None:
    # Foxglove's examples: the child's origin is the translation; 90° about z, (1, 2, 0): the
    # child's (1, 2, 0) is the parent's (-1, 3, 0), its x axis the parent's y
    pose = pose_in_frame(5, (1.0, 2.0, 0.0), 0.0, 0.0, math.pi / 2)
    tf = frame_transform_from_pose(5, "quad1/truth", pose)
    assert tf["parent_frame_id"] == "world" and tf["child_frame_id"] == "quad1/truth"
    t = np.array([tf["translation"][a] for a in "xyz"])
    assert _rotate(tf["rotation"], np.zeros(3)) + t == pytest.approx([1, 2, 0])
    assert _rotate(tf["rotation"], np.array([1.0, 2.0, 0.0])) + t == pytest.approx([-1, 3, 0])
    assert tf["rotation"]["z"] == pytest.approx(math.sqrt(0.5))  # Foxglove's (0, 0, .707, .707)
    # a vehicle rolled 0.3 rad at (0.5, -1, 2): its body z axis in world is R e_z, the truth's
    pose = pose_in_frame(5, (0.5, -1.0, 2.0), 0.3, 0.0, 0.0)
    tf = frame_transform_from_pose(5, "quad1/truth", pose)
    up = _rotate(tf["rotation"], np.array([0.0, 0.0, 1.0]))
    assert up == pytest.approx([0.0, -math.sin(0.3), math.cos(0.3)])
    _validate(tf, "foxglove.FrameTransform")
    ident = {"x": 0, "y": 0, "z": 0, "w": 1}
    tf = frame_transform(7, "quad1/estimate", {"x": 0, "y": 0, "z": 1}, ident)
    _validate(tf, "foxglove.FrameTransform")


def test_body_is_to_scale_frame_locked_and_valid() -> None:
    g = BodyGeometry.plus(0.125, 0.0635)
    scene = body_scene(1_000, "quad1/truth", g, label="quad1")
    _validate(scene, "foxglove.SceneUpdate")
    (e,) = scene["entities"]
    assert e["frame_id"] == "quad1/truth" and e["frame_locked"] is True
    assert e["lifetime"] == {"sec": 0, "nsec": 0}
    assert len(e["cylinders"]) == 4 and len(e["cubes"]) == 5  # hub + 4 arms
    for c, hub in zip(e["cylinders"], g.rotors, strict=True):
        assert c["size"]["x"] == pytest.approx(2 * 0.0635)
        assert (c["pose"]["position"]["x"], c["pose"]["position"]["y"]) == pytest.approx(hub)
    for arm in e["cubes"][1:]:
        assert arm["size"]["x"] == pytest.approx(0.125)  # centre to hub
    sp = setpoint_scene(2_000, "quad1", {"x": 1.0, "y": 0.0, "z": 1.0})
    _validate(sp, "foxglove.SceneUpdate")
    assert sp["entities"][0]["frame_id"] == "world"
    assert BodyGeometry.cross(0.2, 0.05).rotors[0] == pytest.approx((0.2 / 2**0.5, 0.2 / 2**0.5))


def test_station_geometry_matches_the_emulators_vehicle() -> None:
    from firmware_emu.physics.vehicles import HORC250 as EMU
    from firmware_emu.sim.log import body_geometry
    from groundstation.station.config import HORC250

    assert HORC250.arm_length_m == pytest.approx(EMU.arm_length_m)
    emu = body_geometry(EMU)
    assert emu.rotor_radius_m == pytest.approx(HORC250.rotor_radius_m)
    station = BodyGeometry.plus(HORC250.arm_length_m, 0.0).rotors
    assert np.allclose(sorted(emu.rotors), sorted(station))  # the same plus layout


def _station(t: float, est: tuple[float, float, float], sp: tuple[float, float, float]) -> Any:
    xyz = lambda v: {"x": v[0], "y": v[1], "z": v[2]}  # noqa: E731
    return {
        "t": t,
        "mode": "goto",
        "position_estimate": xyz(est),
        "velocity_estimate": xyz((0, 0, 0)),
        "position_setpoint": xyz(sp),
        "sent": True,
    }


def test_ground_station_journal_writes_estimate_frame_body_and_set_point() -> None:
    from groundstation.runtime.journal import Journal

    j = Journal()
    j.scene.geometry["quad1"] = BodyGeometry.plus(0.2, 0.1)
    j.record("/quad1/mocap/pose", 0.0, pose_in_frame(0, (1.0, 2.0, 1.0), 0.0, 0.0, 0.5))
    for k in range(30):
        t = 0.05 * k
        j.record("/quad1/station", t, _station(t, (1.0, 2.0, 1.0), (1.0, 2.0, 1.0 + (k > 10))))
    _, _, records = j.drain()
    by: dict[str, list[Any]] = {}
    for r in records:
        by.setdefault(r.topic, []).append(r)
    assert len(by["/quad1/tf/estimate"]) == 30
    tf = by["/quad1/tf/estimate"][-1].payload
    assert tf["parent_frame_id"] == "world" and tf["child_frame_id"] == "quad1/estimate"
    assert tf["translation"] == {"x": 1.0, "y": 2.0, "z": 1.0}
    assert 2 * math.atan2(tf["rotation"]["z"], tf["rotation"]["w"]) == pytest.approx(0.5)
    (body,) = by["/quad1/scene/body"]
    assert body.payload["entities"][0]["frame_id"] == "quad1/estimate"
    assert body.payload["entities"][0]["cylinders"][0]["size"]["x"] == pytest.approx(0.2)
    sps = [r.payload["entities"][0]["spheres"][0]["pose"]["position"]["z"]
           for r in by["/quad1/scene/setpoint"]]  # fmt: skip
    assert sps == [1.0, 2.0]  # the first, then the move (rate-limited, not every tick)
    for r in records:
        if r.topic.startswith("/quad1/tf") or "/scene/" in r.topic:
            _validate(r.payload, VEHICLE_STREAMS[r.topic.split("/", 2)[2]])


@pytest.mark.slow  # a short lockstep flight (~3 s)
def test_lockstep_log_carries_truth_transforms_body_and_set_point(tmp_path: Path) -> None:
    from firmware_emu.scenarios import get_scenario
    from firmware_emu.sim.log import SimLog
    from firmware_emu.sim.runner import SimConfig, run_scenario

    spec = dataclasses.replace(get_scenario("hover"), calibration_s=1.0)
    out = tmp_path / "h.mcap"
    log = SimLog(out, fw_trace=False)
    try:
        run_scenario(spec, SimConfig(seed=1, flight_s=3.0), log=log)
    finally:
        log.close()
    by: dict[str, list[Any]] = {}
    for m in read_messages(out):
        by.setdefault(m.topic, []).append(m)
    poses, tfs = by["/quad1/truth/pose"], by["/quad1/tf/truth"]
    assert len(tfs) == len(poses) > 100
    for p, tf in zip(poses[::50], tfs[::50], strict=True):
        assert tf.log_time_ns == p.log_time_ns
        assert tf.data["child_frame_id"] == "quad1/truth"
        assert tf.data["translation"] == p.data["pose"]["position"]
        assert tf.data["rotation"] == p.data["pose"]["orientation"]
        _validate(tf.data, "foxglove.FrameTransform")
    (body,) = by["/quad1/scene/body"]
    _validate(body.data, "foxglove.SceneUpdate")
    e = body.data["entities"][0]
    assert e["frame_id"] == "quad1/truth" and len(e["cylinders"]) == 4
    sps = by["/quad1/scene/setpoint"]
    assert sps and sps[-1].data["entities"][0]["spheres"][0]["pose"]["position"]["z"] == 1.0
    _validate(sps[-1].data, "foxglove.SceneUpdate")


def test_layout_file_is_foxglove_layout_with_the_panels() -> None:
    shipped = json.loads(SHIPPED.read_text())
    assert SHIPPED.read_text() == layout_text()  # regenerate with layout_text() if it changed
    assert set(shipped) >= {"configById", "layout", "globalVariables", "userNodes",
                            "playbackConfig"}  # fmt: skip
    panels = shipped["configById"]
    kinds = {pid.split("!")[0] for pid in panels}
    assert {"3D", "Plot", "Log"} <= kinds
    three_d = panels["3D!quadlink"]
    assert three_d["followTf"] == "quad1/truth"
    assert "/quad1/scene/body" in three_d["topics"]
    assert panels["Log!events"]["topicToRender"] == "/events"
    for v in ("quad1", "quad2"):
        pos = [p["value"] for p in panels[f"Plot!{v}-position"]["paths"]]
        assert f"/{v}/station.position_setpoint.x" in pos and f"/{v}/truth/state.position.z" in pos
        att = [p["value"] for p in panels[f"Plot!{v}-attitude"]["paths"]]
        assert f"/{v}/hl_command.roll" in att and f"/{v}/truth/state.euler.pitch" in att
        assert any(".latency_s" in p["value"] for p in panels[f"Plot!{v}-link"]["paths"])

    def leaves(node: Any) -> list[str]:
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(shipped["layout"])) == sorted(panels)  # every panel placed, once
    one = foxglove_layout(("solo",))
    assert (
        "Plot!solo-position" in one["configById"] and "Plot!quad1-position" not in one["configById"]
    )
