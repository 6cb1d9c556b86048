"""Schemas of the control loop and its link: the high-level command and set point, the
autopilot's status, scenario results, link statistics, raw serial bytes, the station's state,
operator requests and the loop's timing. Registered by name in `schemas.SCHEMAS`."""

from __future__ import annotations

from groundstation.mcaplog.schemas.build import num, obj, vec3

SATURATION = obj(
    {
        "roll": {"type": "boolean"},
        "pitch": {"type": "boolean"},
        "thrust_low": {"type": "boolean"},
        "thrust_high": {"type": "boolean"},
    },
    description="which outputs the limits clipped",
)

HL_COMMAND = obj(
    {
        "a_des": vec3("PD output, inertial [m/s²]"),
        "roll": num("limited φ_des, body [rad]"),
        "pitch": num("limited θ_des, body [rad]"),
        "yaw": num("yaw set point, body [rad]"),
        "thrust_n": num("limited collective thrust [N]"),
        "thrust_us": num("collective ESC pulse [µs]"),
        "saturated": SATURATION,
        "position_setpoint": vec3("[m]"),
        "velocity_setpoint": vec3("[m/s]"),
    },
    required=["a_des", "roll", "pitch", "yaw", "thrust_n", "thrust_us", "saturated",
              "position_setpoint"],
    title="quadlink.HLCommand",
    description="High-level controller output, body frame, before the IMU-frame conversion",
)  # fmt: skip

SETPOINT = obj(
    {
        "roll": num("[rad] IMU frame"),
        "pitch": num("[rad] IMU frame"),
        "yaw": num("[rad] IMU frame"),
        "thrust_us": num("collective ESC pulse [µs]"),
        "yaw_mocap": num("measured yaw, IMU frame [rad]"),
        "seq": {"type": "integer", "minimum": 0},
    },
    title="quadlink.Setpoint",
    description="What goes on the wire each HL tick (groundstation.protocol.messages.Setpoint)",
)

AUTOPILOT_STATUS = obj(
    {
        "mode": {"type": "string"},
        "led_on": {"type": "boolean", "description": "calibration LED (on until ready)"},
        "calibration_remaining_s": num("[s]"),
        "armed": {"type": "boolean"},
        "failsafe_stage": {"type": ["integer", "string"]},
    },
    required=[],
    additional=True,
    title="quadlink.AutopilotStatus",
    description="Autopilot state and counters; permissive, extra fields allowed",
)

SCENARIO_RESULT = obj(
    {
        "name": {"type": "string"},
        "passed": {"type": "boolean"},
        "metrics": {"type": "object", "additionalProperties": True},
    },
    required=["name", "passed", "metrics"],
    title="quadlink.ScenarioResult",
)

LINK_STATS = obj(
    {
        "bytes_tx": {"type": "integer", "minimum": 0},
        "bytes_rx": {"type": "integer", "minimum": 0},
        "frames_ok": {"type": "integer", "minimum": 0},
        "frames_bad": {"type": "integer", "minimum": 0},
        "latency_s": num("[s]"),
    },
    required=[],
    additional=True,
    title="quadlink.LinkStats",
    description="Link counters; permissive, extra fields allowed",
)

RAW_BYTES = obj(
    {
        "t": num("[s]"),
        "n": {"type": "integer", "minimum": 0, "description": "number of bytes"},
        "hex": {"type": "string", "description": "the bytes, lowercase hex"},
    },
    required=["n", "hex"],
    title="quadlink.RawBytes",
    description="Raw serial bytes as read or written, for replay and protocol debugging",
)

STATION_STATE = obj(
    {
        "t": num("runtime clock [s]"),
        "mode": {"type": "string", "description": "idle | hold | goto | land | intercept | ..."},
        "position_estimate": vec3("alpha-beta filtered position [m]"),
        "velocity_estimate": vec3("alpha-beta velocity [m/s]"),
        "position_setpoint": vec3("operator set point [m]"),
        "yaw_setpoint": num("[rad]"),
        "sent": {"type": "boolean", "description": "a set point went out on the link this tick"},
        "mocap_age_s": {"type": ["number", "null"], "description": "age of the newest frame [s]"},
        "gain_stage": {
            "type": ["string", "null"],
            "description": "gain schedule and stage in force (intercept/dock, joint/moderate)",
        },
        "gains": {
            "type": "object",
            "description": "position PD gains in force: kp [1/s²], kd [1/s] per axis",
            "properties": {
                "kp": {"type": "array", "items": {"type": "number"}},
                "kd": {"type": "array", "items": {"type": "number"}},
            },
        },
    },
    required=["t", "mode", "position_estimate", "velocity_estimate", "position_setpoint", "sent"],
    additional=True,
    title="quadlink.StationState",
    description="The ground station's high-level tick for one vehicle: mode, estimate, set point",
)

OPERATOR_REQUEST = obj(
    {
        "t": num("runtime clock [s]"),
        "kind": {"type": "string", "description": "SetTarget | VehicleAction | SetGains | ..."},
        "request": {"type": "object", "additionalProperties": True},
        "phase": {"type": "string", "enum": ["request", "result"]},
        "ok": {"type": ["boolean", "null"]},
        "message": {"type": "string"},
    },
    required=["t", "kind", "request", "phase"],
    title="quadlink.OperatorRequest",
    description="An operator request as received, and the runtime's answer (refusals say why)",
)

LOOP_STATS = obj(
    {
        "t": num("runtime clock [s]"),
        "rate_hz": num("nominal high-level rate [Hz]"),
        "ticks": {"type": "integer", "minimum": 0},
        "period_error_p50_s": {"type": ["number", "null"]},
        "period_error_p99_s": {"type": ["number", "null"]},
        "period_error_max_s": num("[s]"),
        "overruns": {"type": "integer", "minimum": 0, "description": "periods > 2x nominal"},
        "cpu_s": num("user + system CPU time of the runtime process [s]"),
    },
    required=["t", "rate_hz", "ticks", "period_error_p50_s", "period_error_p99_s"],
    additional=True,
    title="quadlink.LoopStats",
    description="Timing of the ground station's high-level loop since it started",
)
