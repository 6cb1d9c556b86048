"""JSON schemas of every MCAP channel (schema encoding "jsonschema", message encoding "json").

Foxglove's well-known schemas are used where one fits (`foxglove.PoseInFrame`, `foxglove.Log`,
`foxglove.FrameTransform`, `foxglove.SceneUpdate`: `scene.py`) so Foxglove's 3D and Log panels
understand them; the rest are ours, named `quadlink.<Name>`.
Units are SI and radians unless a field name says otherwise (`thrust_us`, `pulses_us`).
"""

from __future__ import annotations

import enum
import json
from typing import Any

from groundstation.mcaplog.schemas.build import JsonSchema
from groundstation.mcaplog.schemas.build import num as _num
from groundstation.mcaplog.schemas.build import obj as _obj
from groundstation.mcaplog.schemas.build import vec3 as _vec3
from groundstation.mcaplog.schemas.loop import (
    AUTOPILOT_STATUS,
    HL_COMMAND,
    LINK_STATS,
    LOOP_STATS,
    OPERATOR_REQUEST,
    RAW_BYTES,
    SCENARIO_RESULT,
    SETPOINT,
    STATION_STATE,
)
from groundstation.mcaplog.schemas.scene import FRAME_TRANSFORM, SCENE_UPDATE

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"


class LogLevel(enum.IntEnum):
    """foxglove.Log levels."""

    UNKNOWN = 0
    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    FATAL = 5


_TIME = _obj(
    {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
    title="time",
    description="Timestamp",
)

_POSE_IN_FRAME = _obj(
    {
        "timestamp": _TIME,
        "frame_id": {"type": "string", "description": "Frame of reference for the pose"},
        "pose": _obj(
            {
                "position": _obj(
                    {"x": _num("x [m]"), "y": _num("y [m]"), "z": _num("z [m]")},
                    title="foxglove.Vector3",
                ),
                "orientation": _obj(
                    {"x": _num("x"), "y": _num("y"), "z": _num("z"), "w": _num("w")},
                    title="foxglove.Quaternion",
                ),
            },
            title="foxglove.Pose",
        ),
    },
    title="foxglove.PoseInFrame",
    description="A timestamped pose in a named coordinate frame",
)

_LOG = _obj(
    {
        "timestamp": _TIME,
        "level": {
            "type": "integer",
            "enum": [int(v) for v in LogLevel],
            "description": "0 UNKNOWN, 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL",
        },
        "message": {"type": "string"},
        "name": {"type": "string", "description": "Component that logged the event"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
    title="foxglove.Log",
    description="A log message",
)

_EULER = _obj(
    {"roll": _num("φ [rad]"), "pitch": _num("θ [rad]"), "yaw": _num("ψ [rad]")},
    description="Z-Y-X Euler angles, body FLU w.r.t. inertial z-up",
)

_VEHICLE_STATE = _obj(
    {
        "t": _num("simulation time [s]"),
        "position": _vec3("inertial position, z up [m]"),
        "velocity": _vec3("inertial velocity [m/s]"),
        "euler": _EULER,
        "body_rates": _obj(
            {"p": _num("[rad/s]"), "q": _num("[rad/s]"), "r": _num("[rad/s]")},
            description="body angular rates",
        ),
        "motor_speeds": {
            "type": "array",
            "items": {"type": "number"},
            "description": "rotor speeds [rad/s], 4 (or 8 when coupled)",
        },
        "coupled": {"type": "boolean", "description": "part of a coupled body"},
    },
    required=["t", "position", "velocity", "euler", "body_rates", "motor_speeds"],
    title="quadlink.VehicleState",
    description="Ground-truth 12-state of one vehicle (THESIS-NOTES §1)",
)

_IMU_SAMPLE = _obj(
    {
        "t": _num("sample time [s]"),
        "roll": _num("[rad] IMU frame"),
        "pitch": _num("[rad] IMU frame"),
        "yaw": _num("[rad] IMU frame"),
        "p": _num("[rad/s] IMU frame"),
        "q": _num("[rad/s] IMU frame"),
        "r": _num("[rad/s] IMU frame"),
    },
    required=["roll", "pitch", "yaw", "p", "q", "r"],
    title="quadlink.ImuSample",
    description="Attitude and rates as the IMU reports them, IMU frame = diag(1,-1,-1) body",
)

_MOTOR_PULSES = _obj(
    {
        "t": _num("[s]"),
        "pulses_us": {
            "type": "array",
            "items": {"type": "number"},
            "description": "ESC pulse per motor [µs]",
        },
    },
    required=["pulses_us"],
    title="quadlink.MotorPulses",
)

_FIRMWARE_SETUP = _obj(
    {
        "vehicle": {"type": "string"},
        "t_boot": _num("autopilot boot time [s]"),
        "firmware": {"type": "object", "additionalProperties": True,
                     "description": "firmware_emu.autopilot.comms.FirmwareConfig fields"},
        "autopilot": {"type": "object", "additionalProperties": True,
                      "description": "firmware_emu.autopilot.params.AutopilotParams fields"},
    },
    title="quadlink.FirmwareSetup",
    description="Everything needed to rebuild the firmware twin for `firmware-emu replay`",
)  # fmt: skip

_FIRMWARE_TRACE = _obj(
    {
        "t": _num("tick time [s]"),
        "rx": {"type": "string", "description": "bytes given to Firmware.receive (after the "
               "link model), lowercase hex"},
        "reply": {"type": "string", "description": "receive() + outgoing() bytes, hex"},
        "imu": {"type": "array", "items": {"type": "number"}, "minItems": 7, "maxItems": 7,
                "description": "the ImuSample Autopilot.step got: t, roll, pitch, yaw, p, q, r"},
        "pulses_us": {"type": "array", "items": {"type": "number"},
                      "description": "what Autopilot.step returned [µs]"},
    },
    title="quadlink.FirmwareTrace",
    description="The firmware boundary of one 200 Hz tick, for bit-exact regression from logs",
)  # fmt: skip

SCHEMAS: dict[str, JsonSchema] = {
    "foxglove.PoseInFrame": _POSE_IN_FRAME,
    "foxglove.Log": _LOG,
    "foxglove.FrameTransform": FRAME_TRANSFORM,
    "foxglove.SceneUpdate": SCENE_UPDATE,
    "quadlink.VehicleState": _VEHICLE_STATE,
    "quadlink.ImuSample": _IMU_SAMPLE,
    "quadlink.MotorPulses": _MOTOR_PULSES,
    "quadlink.HLCommand": HL_COMMAND,
    "quadlink.Setpoint": SETPOINT,
    "quadlink.AutopilotStatus": AUTOPILOT_STATUS,
    "quadlink.ScenarioResult": SCENARIO_RESULT,
    "quadlink.LinkStats": LINK_STATS,
    "quadlink.RawBytes": RAW_BYTES,
    "quadlink.StationState": STATION_STATE,
    "quadlink.OperatorRequest": OPERATOR_REQUEST,
    "quadlink.LoopStats": LOOP_STATS,
    "quadlink.FirmwareSetup": _FIRMWARE_SETUP,
    "quadlink.FirmwareTrace": _FIRMWARE_TRACE,
}


def schema_bytes(name: str) -> bytes:
    """The schema `name` as the bytes stored in the MCAP Schema record."""
    return json.dumps(SCHEMAS[name], separators=(",", ":"), ensure_ascii=False).encode()


_JSON_TYPES: dict[str, tuple[type, ...]] = {
    "object": (dict,),
    "array": (list, tuple),
    "string": (str,),
    "integer": (int,),
    "number": (int, float),
    "boolean": (bool,),
    "null": (type(None),),
}


def validation_errors(payload: Any, schema: JsonSchema, path: str = "$") -> list[str]:
    """Check `payload` against the subset of JSON Schema used above (type, properties,
    required, additionalProperties, items, enum, minimum, maximum). Empty list = valid."""
    errors: list[str] = []
    types = schema.get("type")
    if types is not None:
        names = [types] if isinstance(types, str) else list(types)
        ok = False
        for t in names:
            py = _JSON_TYPES[t]
            if isinstance(payload, bool) and t in ("integer", "number"):
                continue
            if isinstance(payload, py):
                ok = True
        if not ok:
            return [f"{path}: expected {types}, got {type(payload).__name__}"]
    if "enum" in schema and payload not in schema["enum"]:
        errors.append(f"{path}: {payload!r} not in {schema['enum']}")
    if isinstance(payload, int | float) and not isinstance(payload, bool):
        if "minimum" in schema and payload < schema["minimum"]:
            errors.append(f"{path}: {payload} < minimum {schema['minimum']}")
        if "maximum" in schema and payload > schema["maximum"]:
            errors.append(f"{path}: {payload} > maximum {schema['maximum']}")
    if isinstance(payload, dict):
        props: dict[str, JsonSchema] = schema.get("properties", {})
        for key in schema.get("required", []):
            if key not in payload:
                errors.append(f"{path}: missing required field {key!r}")
        for key, value in payload.items():
            if key in props:
                errors.extend(validation_errors(value, props[key], f"{path}.{key}"))
            elif schema.get("additionalProperties", True) is False:
                errors.append(f"{path}: unexpected field {key!r}")
    if isinstance(payload, list | tuple) and "items" in schema:
        for i, item in enumerate(payload):
            errors.extend(validation_errors(item, schema["items"], f"{path}[{i}]"))
    return errors
