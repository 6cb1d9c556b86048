"""One valid payload of every schema (`SAMPLES`) and every topic of one vehicle (`all_topics`).

Shared by the mcaplog tests (tests/groundstation/mcaplog/: test_mcaplog, test_mcaplog_speed,
test_foxglove_schemas).
"""

from __future__ import annotations

from typing import Any

from groundstation.mcaplog.payloads import pose_in_frame, setpoint, vehicle_state
from groundstation.mcaplog.scene import BodyGeometry, body_scene, frame_transform_from_pose
from groundstation.mcaplog.topics import GLOBAL_TOPICS, VEHICLE_STREAMS, vehicle_topic
from groundstation.protocol.messages import Setpoint

SAMPLES: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": pose_in_frame(1_500_000_000, (1.0, -2.0, 0.5), 0.1, -0.2, 2.0),
    "foxglove.FrameTransform": frame_transform_from_pose(
        1_500_000_000, "quad1/truth", pose_in_frame(1_500_000_000, (1.0, -2.0, 0.5), 0.1, 0, 2.0)
    ),
    "foxglove.SceneUpdate": body_scene(
        1_500_000_000, "quad1/truth", BodyGeometry.plus(0.125, 0.0635), label="quad1"
    ),
    "foxglove.Log": {
        "timestamp": {"sec": 3, "nsec": 5},
        "level": 3,
        "message": "link lost",
        "name": "station",
        "file": "station.py",
        "line": 42,
    },
    "quadlink.VehicleState": vehicle_state(
        1.25,
        (0.0, 1.0, 2.0),
        (0.1, 0.2, -0.3),
        (0.01, -0.02, 1.5),
        (0.1, 0.0, -0.1),
        (620.6, 620.7, 620.5, 620.6),
        coupled=False,
    ),
    "quadlink.ImuSample": {
        "t": 0.5,
        "roll": 0.01,
        "pitch": -0.02,
        "yaw": -1.5,
        "p": 0.0,
        "q": 0.1,
        "r": -0.2,
    },
    "quadlink.MotorPulses": {"t": 0.5, "pulses_us": [1500.0, 1510.5, 1490.0, 1500.25]},
    "quadlink.HLCommand": {
        "a_des": {"x": 0.1, "y": -0.2, "z": 0.0},
        "roll": 0.02,
        "pitch": 0.01,
        "yaw": 0.3,
        "thrust_n": 5.1,
        "thrust_us": 1500.0,
        "saturated": {"roll": False, "pitch": True, "thrust_low": False, "thrust_high": False},
        "position_setpoint": {"x": 1.0, "y": 1.0, "z": 1.0},
        "velocity_setpoint": {"x": 0.0, "y": 0.0, "z": 0.0},
    },
    "quadlink.Setpoint": setpoint(Setpoint(0.1, -0.05, -0.3, 1520.0, -0.29, seq=12)),
    "quadlink.AutopilotStatus": {
        "mode": "calibrating",
        "led_on": True,
        "calibration_remaining_s": 12.5,
        "armed": False,
        "failsafe_stage": 0,
        "loop_hz": 250.0,
    },
    "quadlink.ScenarioResult": {
        "name": "static_coupling",
        "passed": True,
        "metrics": {"settle_s": 4.2, "saturated_s": 0.3},
    },
    "quadlink.RawBytes": {"t": 1.25, "n": 3, "hex": "a55aff"},
    "quadlink.StationState": {
        "t": 12.5,
        "mode": "goto",
        "position_estimate": {"x": 0.9, "y": 0.0, "z": 1.02},
        "velocity_estimate": {"x": 0.1, "y": 0.0, "z": -0.01},
        "position_setpoint": {"x": 1.0, "y": 0.0, "z": 1.0},
        "yaw_setpoint": 0.0,
        "sent": True,
        "mocap_age_s": 0.004,
    },
    "quadlink.OperatorRequest": {
        "t": 3.0,
        "kind": "SetTarget",
        "request": {"vehicle": "quad1", "position": [0.0, 0.0, -1.0], "yaw": 0.0},
        "phase": "result",
        "ok": False,
        "message": "z = -1.00 m is below the ground: altitude must be >= 0 m",
    },
    "quadlink.FirmwareSetup": {
        "vehicle": "quad1",
        "t_boot": 0.0,
        "firmware": {"protocol": "v2", "baud": 19200},
        "autopilot": {"rate_hz": 200.0, "rate_p_us": [18.0, 18.0, 70.0]},
    },
    "quadlink.FirmwareTrace": {
        "t": 1.005,
        "rx": "fe0102",
        "reply": "",
        "imu": [1.005, 0.01, -0.02, 0.0, 0.1, 0.2, 0.3],
        "pulses_us": [1000.0, 1000.0, 1000.0, 1000.0],
    },
    "quadlink.LoopStats": {
        "t": 60.0,
        "rate_hz": 20.0,
        "ticks": 1200,
        "period_error_p50_s": 0.00004,
        "period_error_p99_s": 0.0005,
        "period_error_max_s": 0.0012,
        "overruns": 0,
        "cpu_s": 1.5,
    },
    "quadlink.LinkStats": {
        "bytes_tx": 100,
        "bytes_rx": 80,
        "frames_ok": 9,
        "frames_bad": 1,
        "latency_s": 0.02,
    },
}


def all_topics(vehicle: str = "quad1") -> dict[str, str]:
    topics = {vehicle_topic(vehicle, s): schema for s, schema in VEHICLE_STREAMS.items()}
    topics.update(GLOBAL_TOPICS)
    return topics
