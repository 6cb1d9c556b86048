"""Every MCAP topic and the schema it carries: the one place that defines them.

Per-vehicle topics are `/<vehicle>/<stream>` (e.g. `/quad1/truth/pose`); global topics are
`/events` (foxglove.Log), `/scenario/result`, `/scene/geofence` and the like. A vehicle name is
a letter followed by letters, digits or underscores.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from groundstation.mcaplog.errors import McapLogError, UnknownTopicError

# Per-vehicle stream → schema name.
VEHICLE_STREAMS: dict[str, str] = {
    "truth/pose": "foxglove.PoseInFrame",  # emulator ground truth, for Foxglove's 3D panel
    "truth/state": "quadlink.VehicleState",  # emulator ground truth, full 12-state
    "mocap/pose": "foxglove.PoseInFrame",  # what the ground station's mocap source reported
    "imu": "quadlink.ImuSample",  # the IMU model's output (IMU frame)
    "motors": "quadlink.MotorPulses",  # the autopilot's ESC pulses
    "hl_command": "quadlink.HLCommand",  # high-level controller output (body frame)
    "setpoint": "quadlink.Setpoint",  # what was sent on the wire (IMU frame)
    "autopilot": "quadlink.AutopilotStatus",  # telemetry / autopilot state
    "link": "quadlink.LinkStats",  # link counters
    "serial/rx": "quadlink.RawBytes",  # bytes received on the vehicle's (or station's) port
    "serial/tx": "quadlink.RawBytes",  # bytes written to it
    "station": "quadlink.StationState",  # the ground station's per-tick decision (mode, estimate)
    "fw/config": "quadlink.FirmwareSetup",  # emulator: how the firmware twin was built (replay)
    "fw/trace": "quadlink.FirmwareTrace",  # emulator: firmware inputs/outputs every 200 Hz tick
    # Foxglove's 3D panel (mcaplog/scene.py): frames world → <vehicle>/truth (emulator) and
    # world → <vehicle>/estimate (ground station), the body drawn in them, the set point
    "tf/truth": "foxglove.FrameTransform",  # emulator: world → <vehicle>/truth
    "tf/estimate": "foxglove.FrameTransform",  # ground station: world → <vehicle>/estimate
    "scene/body": "foxglove.SceneUpdate",  # arms and rotors to scale, locked to those frames
    "scene/setpoint": "foxglove.SceneUpdate",  # the position set point, a marker in world
    "scene/stack": "foxglove.SceneUpdate",  # ground station, on the upper: the coupled stack
}

EVENTS_TOPIC = "/events"
SCENARIO_RESULT_TOPIC = "/scenario/result"
OPERATOR_TOPIC = "/operator"
LOOP_TOPIC = "/runtime/loop"
GEOFENCE_TOPIC = "/scene/geofence"  # ground station: the geofence box in world (mcaplog/scene.py)

GLOBAL_TOPICS: dict[str, str] = {
    EVENTS_TOPIC: "foxglove.Log",
    SCENARIO_RESULT_TOPIC: "quadlink.ScenarioResult",
    OPERATOR_TOPIC: "quadlink.OperatorRequest",  # what the operator asked, and the answer
    LOOP_TOPIC: "quadlink.LoopStats",  # the ground station's high-level loop timing
    GEOFENCE_TOPIC: "foxglove.SceneUpdate",
}

_VEHICLE_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def vehicle_topic(vehicle: str, stream: str) -> str:
    """`/<vehicle>/<stream>`, checked against the streams defined above."""
    if not _VEHICLE_RE.fullmatch(vehicle):
        raise McapLogError(
            f"bad vehicle name {vehicle!r}: use a letter then letters, digits or '_' (e.g. quad1)"
        )
    if stream not in VEHICLE_STREAMS:
        raise UnknownTopicError(
            f"unknown vehicle stream {stream!r}; known: {sorted(VEHICLE_STREAMS)} "
            "(add new ones in groundstation/mcaplog/topics.py)"
        )
    return f"/{vehicle}/{stream}"


def schema_for_topic(topic: str) -> str:
    """Schema name of `topic`; raises UnknownTopicError for topics not defined here."""
    if topic in GLOBAL_TOPICS:
        return GLOBAL_TOPICS[topic]
    parts = topic.split("/", 2)
    if len(parts) == 3 and parts[0] == "" and _VEHICLE_RE.fullmatch(parts[1]):
        schema = VEHICLE_STREAMS.get(parts[2])
        if schema is not None:
            return schema
    raise UnknownTopicError(
        f"unknown topic {topic!r}: expected one of {sorted(GLOBAL_TOPICS)} or "
        f"/<vehicle>/<stream> with stream in {sorted(VEHICLE_STREAMS)} "
        "(add new ones in groundstation/mcaplog/topics.py)"
    )


@dataclass(frozen=True)
class VehicleTopics:
    """All topic names of one vehicle: `VehicleTopics.of("quad1").setpoint == "/quad1/setpoint"`."""

    vehicle: str
    truth_pose: str
    truth_state: str
    mocap_pose: str
    imu: str
    motors: str
    hl_command: str
    setpoint: str
    autopilot: str
    link: str
    serial_rx: str
    serial_tx: str
    station: str
    fw_config: str
    fw_trace: str
    tf_truth: str
    tf_estimate: str
    scene_body: str
    scene_setpoint: str
    scene_stack: str

    @classmethod
    def of(cls, vehicle: str) -> VehicleTopics:
        return cls(
            vehicle=vehicle,
            **{s.replace("/", "_"): vehicle_topic(vehicle, s) for s in VEHICLE_STREAMS},
        )
