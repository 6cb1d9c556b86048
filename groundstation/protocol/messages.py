"""Decoded messages between the ground station and the autopilot.

These are what the byte protocol (issue 4) decodes to and encodes from. Angles are in the
IMU frame (diag(1, −1, −1) of the body frame, THESIS-NOTES eq. 4.5) and in radians; thrust is
the ESC pulse the ground station's thrust map chose, in microseconds.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


@dataclass(frozen=True)
class Setpoint:
    """One high-level command, as sent once per HL tick (THESIS-NOTES §5)."""

    roll: float  # desired roll, IMU frame [rad]
    pitch: float  # desired pitch, IMU frame [rad]
    yaw: float  # desired yaw, IMU frame [rad]
    thrust_us: float  # collective ESC pulse [µs]
    yaw_mocap: float  # yaw measured by motion capture, IMU frame [rad]
    seq: int = 0  # sequence number (v2 framing); 0 when the wire has none


class CommandKind(enum.IntEnum):
    ARM = 1
    DISARM = 2
    CALIBRATE = 3
    KILL = 4


@dataclass(frozen=True)
class Command:
    kind: CommandKind
    seq: int = 0


@dataclass(frozen=True)
class CommandAck:
    kind: CommandKind
    seq: int
    accepted: bool
    reason: str = ""
