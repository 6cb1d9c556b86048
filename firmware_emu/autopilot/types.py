"""Modes, failsafe stages, status snapshot and the byte seam's protocols of the autopilot."""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from groundstation.protocol.messages import CommandAck


class AutopilotMode(enum.Enum):
    CALIBRATING = "calibrating"  # LED on; arming refused
    DISARMED = "disarmed"
    ARMED = "armed"


class FailsafeStage(enum.Enum):
    NONE = "none"
    LEVEL_DESCEND = "level_descend"
    MOTORS_OFF = "motors_off"  # vehicle disarmed; re-arm to fly


class MessageDecoder(Protocol):
    """Turns received bytes into decoded messages (Setpoint, Command, …); keeps partial frames."""

    def feed(self, data: bytes) -> Sequence[object]: ...


class MessageEncoder(Protocol):
    """Turns a reply into bytes for the link."""

    def encode(self, message: CommandAck) -> bytes: ...


@dataclass(frozen=True)
class AutopilotStatus:
    """Snapshot for telemetry and tests. Angles IMU frame [rad], rates [rad/s], pulses [µs]."""

    mode: AutopilotMode
    led_on: bool
    calibration_remaining_s: float
    armed: bool
    failsafe_stage: FailsafeStage
    attitude: tuple[float, float, float]  # (roll, pitch, yaw) estimate
    rates: tuple[float, float, float]  # calibrated (p, q, r)
    pulses_us: tuple[float, ...]  # last outputs
    integrators_us: tuple[float, float, float]  # rate-loop I terms
    last_seq: int | None  # seq of the last valid setpoint applied
    last_seq_t: float | None  # when it arrived [s]
    setpoints_accepted: int
    setpoints_rejected: int
    unknown_messages: int  # decoded messages that were neither Setpoint nor Command
    loop_count: int
