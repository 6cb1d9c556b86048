"""Foxglove's 3D scene of a log: frame transforms, each vehicle's body, its set point. Pure.

Frames (Foxglove's FrameTransform is parent → child: the child frame's origin and orientation
in the parent, see `schemas/scene.py`):

    world ─► <vehicle>/truth      the emulator's ground truth      (/<vehicle>/tf/truth)
    world ─► <vehicle>/estimate   the ground station's estimate    (/<vehicle>/tf/estimate)

`world` is the motion-capture frame (x, y horizontal, z up, metres); a vehicle frame is its
body frame (FLU, origin at the CG). The body (`body_scene`: a hub cube, one arm cube and one
rotor disc per rotor, to scale from `BodyGeometry`) is a `foxglove.SceneUpdate` on
/<vehicle>/scene/body whose entities are frame-locked to the vehicle frame, so it moves with
the transforms; it is written once per frame (entities without a lifetime stay until
replaced). The set point (`setpoint_scene`) is a sphere in `world` on /<vehicle>/scene/setpoint.
The ground station also draws its geofence (`geofence_scene`: the box's 12 edges, a line list in
`world`, on /scene/geofence) and, while a pair is coupled, the stack (`stack_scene`: a rod from
the upper's estimate frame down to the lower, frame-locked to the upper, on
/<upper>/scene/stack; deleted when the pair is no longer coupled).

`EstimateScene` derives the ground station's records from what its journal already logs: each
/<vehicle>/station record (the alpha-beta position estimate and the set point) gives the
estimate frame, with the yaw of the newest /<vehicle>/mocap/pose (the station estimates no
roll or pitch; the autopilot's telemetry has them, the 3D view shows the truth's). The station
records' `mode` says when both of a pair are "coupled".
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from groundstation.mcaplog.payloads import Quaternion, timestamp
from groundstation.mcaplog.topics import GEOFENCE_TOPIC

WORLD_FRAME = "world"
SETPOINT_PERIOD_S = 0.1  # the estimate side writes a moving set point marker at most at 10 Hz
SETPOINT_REFRESH_S = 1.0  # and a still one once a second

Color = tuple[float, float, float, float]  # r, g, b, a in 0-1
TRUTH_COLOR: Color = (0.20, 0.45, 0.90, 1.0)
ESTIMATE_COLOR: Color = (0.95, 0.55, 0.10, 0.6)
SETPOINT_COLOR: Color = (0.10, 0.80, 0.30, 0.8)
GEOFENCE_COLOR: Color = (0.90, 0.20, 0.20, 0.8)
STACK_COLOR: Color = (0.75, 0.30, 0.85, 0.9)
LINE_LIST = 2  # foxglove.LineType
MATCHING_ID = 0  # foxglove.SceneEntityDeletionType
Box = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]  # (lo, hi) x, y, z [m]
_IDENTITY: dict[str, float] = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def truth_frame(vehicle: str) -> str:
    return f"{vehicle}/truth"


def estimate_frame(vehicle: str) -> str:
    return f"{vehicle}/estimate"


@dataclass(frozen=True)
class BodyGeometry:
    """What the 3D view draws of a multirotor, body frame FLU [m]."""

    rotors: tuple[tuple[float, float], ...]  # hub positions (x, y) [m]
    rotor_radius_m: float  # propeller radius [m]
    arm_width_m: float = 0.02  # [m]
    hub_size_m: float = 0.07  # centre plate, square [m]
    source: str = ""

    @classmethod
    def plus(cls, arm_length_m: float, rotor_radius_m: float, source: str = "") -> BodyGeometry:
        """Four rotors on the body axes (front, left, back, right) at `arm_length_m`."""
        a = float(arm_length_m)
        return cls(((a, 0.0), (0.0, a), (-a, 0.0), (0.0, -a)), float(rotor_radius_m), source=source)

    @classmethod
    def cross(cls, arm_length_m: float, rotor_radius_m: float, source: str = "") -> BodyGeometry:
        """Four rotors at ±45° (an x frame) at `arm_length_m` from the centre."""
        a = float(arm_length_m) / math.sqrt(2.0)
        hubs = ((a, a), (-a, a), (-a, -a), (a, -a))
        return cls(hubs, float(rotor_radius_m), source=source)


def _xyz(x: float, y: float, z: float) -> dict[str, float]:
    return {"x": x, "y": y, "z": z}


def _rgba(c: Color) -> dict[str, float]:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def _pose(x: float, y: float, z: float, q: Mapping[str, float] = _IDENTITY) -> dict[str, Any]:
    return {"position": _xyz(x, y, z), "orientation": dict(q)}


def frame_transform(
    t_ns: int,
    child: str,
    translation: Mapping[str, float],
    rotation: Mapping[str, float],
    parent: str = WORLD_FRAME,
) -> dict[str, Any]:
    """foxglove.FrameTransform parent → child: `translation` is the child's origin in the
    parent [m], `rotation` (x, y, z, w) the child's orientation (child → parent rotation)."""
    return {
        "timestamp": timestamp(t_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": translation,
        "rotation": rotation,
    }


def frame_transform_from_pose(t_ns: int, child: str, pose: Mapping[str, Any]) -> dict[str, Any]:
    """The transform world → `child` of a foxglove.PoseInFrame payload in `world` (the pose's
    position and orientation dicts are shared, not copied: payloads are encoded right away)."""
    p = pose["pose"]
    return {
        "timestamp": pose["timestamp"],
        "parent_frame_id": pose.get("frame_id", WORLD_FRAME),
        "child_frame_id": child,
        "translation": p["position"],
        "rotation": p["orientation"],
    }


def _yaw_quaternion(yaw: float) -> Quaternion:
    h = float(yaw) / 2
    w, z = math.cos(h), math.sin(h)
    return (0.0, 0.0, -z, -w) if w < 0 else (0.0, 0.0, z, w)


def _entity(t_ns: int, frame: str, eid: str, locked: bool, **prims: list[Any]) -> dict[str, Any]:
    e: dict[str, Any] = {
        "timestamp": timestamp(t_ns),
        "frame_id": frame,
        "id": eid,
        "lifetime": {"sec": 0, "nsec": 0},  # stays until replaced
        "frame_locked": locked,
        "metadata": [],
        "arrows": [],
        "cubes": [],
        "spheres": [],
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    }
    e.update(prims)
    return e


def body_entity(
    t_ns: int, frame: str, geometry: BodyGeometry, color: Color, label: str = ""
) -> dict[str, Any]:
    """One vehicle's body in its frame: hub, arms (cubes from the centre to each hub) and rotor
    discs (flat cylinders, the propeller's diameter), frame-locked so that it follows the frame."""
    g = geometry
    arm_color = _rgba(color)
    disc_color = _rgba((color[0], color[1], color[2], 0.35 * color[3]))
    h = g.hub_size_m
    cubes = [{"pose": _pose(0.0, 0.0, 0.0), "size": _xyz(h, h, 0.02), "color": arm_color}]
    cylinders = []
    for x, y in g.rotors:
        length = math.hypot(x, y)
        q = _yaw_quaternion(math.atan2(y, x))
        qd = {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}
        cubes.append({"pose": _pose(x / 2, y / 2, 0.0, qd),
                      "size": _xyz(length, g.arm_width_m, 0.01), "color": arm_color})  # fmt: skip
        d = 2.0 * g.rotor_radius_m
        cylinders.append({"pose": _pose(x, y, 0.02), "size": _xyz(d, d, 0.005),
                          "bottom_scale": 1.0, "top_scale": 1.0, "color": disc_color})  # fmt: skip
    texts = []
    if label:
        texts.append({"pose": _pose(0.0, 0.0, 0.08), "billboard": True, "font_size": 14.0,
                      "scale_invariant": True, "color": arm_color, "text": label})  # fmt: skip
    return _entity(t_ns, frame, frame + "/body", True, cubes=cubes, cylinders=cylinders,
                   texts=texts)  # fmt: skip


def body_scene(
    t_ns: int, frame: str, geometry: BodyGeometry, color: Color = TRUTH_COLOR, label: str = ""
) -> dict[str, Any]:
    """foxglove.SceneUpdate drawing one body in `frame` (see `body_entity`)."""
    return {"deletions": [], "entities": [body_entity(t_ns, frame, geometry, color, label)]}


def setpoint_scene(
    t_ns: int, vehicle: str, position: Mapping[str, float], radius_m: float = 0.03
) -> dict[str, Any]:
    """foxglove.SceneUpdate: the position set point of `vehicle` as a sphere in `world`."""
    d = 2.0 * radius_m
    sphere = {"pose": {"position": dict(position), "orientation": dict(_IDENTITY)},
              "size": _xyz(d, d, d), "color": _rgba(SETPOINT_COLOR)}  # fmt: skip
    entity = _entity(t_ns, WORLD_FRAME, f"{vehicle}/setpoint", False, spheres=[sphere])
    return {"deletions": [], "entities": [entity]}


def geofence_scene(t_ns: int, box: Box) -> dict[str, Any]:
    """foxglove.SceneUpdate: the geofence `box` ((lo, hi) in x, y, z [m]) as its 12 edges, a line
    list in `world` (entity id "geofence", so a changed fence replaces the old one)."""
    (x0, x1), (y0, y1), (z0, z1) = box
    corners = [(x, y, z) for z in (z0, z1) for y in (y0, y1) for x in (x0, x1)]  # bit 0 x, 1 y, 2 z
    points = [
        _xyz(*corners[i])
        for a in range(8)
        for bit in (1, 2, 4)
        if not a & bit
        for i in (a, a | bit)
    ]
    line = {"type": LINE_LIST, "pose": _pose(0.0, 0.0, 0.0), "thickness": 2.0,
            "scale_invariant": True, "points": points, "color": _rgba(GEOFENCE_COLOR),
            "colors": [], "indices": []}  # fmt: skip
    entity = _entity(t_ns, WORLD_FRAME, "geofence", False, lines=[line])
    return {"deletions": [], "entities": [entity]}


def stack_scene(t_ns: int, upper: str, lower: str, drop_m: float) -> dict[str, Any]:
    """foxglove.SceneUpdate: the coupled stack, a rod from the upper's estimate frame down
    `drop_m` to the lower (frame-locked to the upper, so it follows the stack), labelled."""
    d = max(float(drop_m), 0.01)
    rod = {"pose": _pose(0.0, 0.0, -d / 2), "size": _xyz(0.03, 0.03, d),
           "bottom_scale": 1.0, "top_scale": 1.0, "color": _rgba(STACK_COLOR)}  # fmt: skip
    text = {"pose": _pose(0.0, 0.0, 0.15), "billboard": True, "font_size": 14.0,
            "scale_invariant": True, "color": _rgba(STACK_COLOR),
            "text": f"coupled: {upper} on {lower}"}  # fmt: skip
    frame = estimate_frame(upper)
    entity = _entity(t_ns, frame, f"{upper}/stack", True, cylinders=[rod], texts=[text])
    return {"deletions": [], "entities": [entity]}


def stack_deletion(t_ns: int, upper: str) -> dict[str, Any]:
    """foxglove.SceneUpdate removing `upper`'s stack entity (the pair is no longer coupled)."""
    deletion = {"timestamp": timestamp(t_ns), "type": MATCHING_ID, "id": f"{upper}/stack"}
    return {"deletions": [deletion], "entities": []}


DEFAULT_GEOMETRY = BodyGeometry.plus(
    0.125, 0.0635, "HORC 250 (thesis ch. 4.1): 125 mm arms, 5 in props"
)


@dataclass
class EstimateScene:
    """The ground station's side of the scene, derived from the records its journal logs.

    `records(topic, t, payload)` yields the extra (topic, t, payload) records that one logged
    record implies: a /<vehicle>/station record gives the transform world → <vehicle>/estimate
    (with the newest mocap yaw), the body once per vehicle and the set point marker (when it
    moved, at most every `SETPOINT_PERIOD_S`). `geometry` by vehicle name (default
    `DEFAULT_GEOMETRY`); the shell sets it from its vehicle configuration, and `geofence` (drawn
    with the first record after it is set or changed) and `pairs` ((upper, lower): the stack is
    drawn when both report mode "coupled", and deleted when either stops) from its settings.
    """

    geometry: dict[str, BodyGeometry] = field(default_factory=dict)
    geofence: Box | None = None
    pairs: tuple[tuple[str, str], ...] = ()
    _fence_drawn: Box | None = None
    _mode: dict[str, str] = field(default_factory=dict)
    _z: dict[str, float] = field(default_factory=dict)
    _stacked: set[str] = field(default_factory=set)
    _yaw: dict[str, float] = field(default_factory=dict)
    _drawn: set[str] = field(default_factory=set)
    _setpoint: dict[str, tuple[float, Any]] = field(default_factory=dict)

    def records(
        self, topic: str, t: float, payload: Mapping[str, Any]
    ) -> Iterator[tuple[str, float, dict[str, Any]]]:
        if self.geofence is not None and self.geofence != self._fence_drawn:
            self._fence_drawn = self.geofence
            yield GEOFENCE_TOPIC, t, geofence_scene(max(0, round(t * 1e9)), self.geofence)
        if not topic.startswith("/"):
            return
        vehicle, _, stream = topic[1:].partition("/")
        if stream == "mocap/pose":
            q = payload["pose"]["orientation"]
            self._yaw[vehicle] = 2.0 * math.atan2(q["z"], q["w"])
            return
        if stream != "station":
            return
        t_ns = max(0, round(t * 1e9))
        frame = estimate_frame(vehicle)
        if vehicle not in self._drawn:
            self._drawn.add(vehicle)
            g = self.geometry.get(vehicle, DEFAULT_GEOMETRY)
            yield (f"/{vehicle}/scene/body", t,
                   body_scene(t_ns, frame, g, ESTIMATE_COLOR, f"{vehicle} (estimate)"))  # fmt: skip
        q = _yaw_quaternion(self._yaw.get(vehicle, 0.0))
        rot = {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}
        yield (f"/{vehicle}/tf/estimate", t,
               frame_transform(t_ns, frame, dict(payload["position_estimate"]), rot))  # fmt: skip
        sp = payload.get("position_setpoint")
        last = self._setpoint.get(vehicle)
        if last is None:
            due = True
        else:
            dt = t - last[0]
            due = dt >= SETPOINT_REFRESH_S or (last[1] != sp and dt >= SETPOINT_PERIOD_S)
        if sp is not None and due:
            self._setpoint[vehicle] = (t, dict(sp))
            yield f"/{vehicle}/scene/setpoint", t, setpoint_scene(t_ns, vehicle, sp)
        if self.pairs:
            self._mode[vehicle] = str(payload.get("mode", ""))
            self._z[vehicle] = float(payload["position_estimate"]["z"])
            yield from self._stack(t, t_ns, vehicle)

    def _stack(
        self, t: float, t_ns: int, vehicle: str
    ) -> Iterator[tuple[str, float, dict[str, Any]]]:
        for upper, lower in self.pairs:
            if vehicle not in (upper, lower):
                continue
            coupled = self._mode.get(upper) == self._mode.get(lower) == "coupled"
            topic = f"/{upper}/scene/stack"
            if coupled and upper not in self._stacked:
                self._stacked.add(upper)
                drop = self._z[upper] - self._z[lower]
                yield topic, t, stack_scene(t_ns, upper, lower, drop)
            elif not coupled and upper in self._stacked:
                self._stacked.discard(upper)
                yield topic, t, stack_deletion(t_ns, upper)
