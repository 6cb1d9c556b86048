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


class AckReason(enum.IntEnum):
    """Why a command was refused (or a remark on an accepted one); one byte on the v2 wire."""

    NONE = 0
    CALIBRATING = 1  # arming refused while the LED is on
    ARMED = 2  # calibrating refused while armed
    THRUST_TOO_HIGH = 3  # arming refused: latest setpoint thrust above the arming limit
    ALREADY_ARMED = 4  # ARM accepted, nothing changed
    UNKNOWN_COMMAND = 5
    OTHER = 255  # a reason the wire has no code for


ACK_REASON_TEXT: dict[AckReason, str] = {
    AckReason.NONE: "",
    AckReason.CALIBRATING: "calibrating: wait for the LED off (telemetry shows the time left)",
    AckReason.ARMED: "armed: disarm before calibrating",
    AckReason.THRUST_TOO_HIGH: "thrust above the arming limit; send idle thrust first",
    AckReason.ALREADY_ARMED: "already armed",
    AckReason.UNKNOWN_COMMAND: "unknown command",
    AckReason.OTHER: "refused for a reason the wire cannot carry; see the vehicle's log",
}


@dataclass(frozen=True)
class CommandAck:
    kind: CommandKind
    seq: int  # seq of the command acknowledged
    accepted: bool
    reason: str = ""  # free text (on the v2 wire only `reason_code` travels)
    reason_code: AckReason | None = None  # None: the v2 encoder classifies `reason`


class VehicleMode(enum.IntEnum):
    """Autopilot mode as carried by telemetry (names match firmware_emu's `Mode`)."""

    CALIBRATING = 0
    DISARMED = 1
    ARMED = 2


class Failsafe(enum.IntEnum):
    """Link-loss failsafe stage as carried by telemetry (names match `FailsafeStage`)."""

    NONE = 0
    LEVEL_DESCEND = 1
    MOTORS_OFF = 2


class ResetCause(enum.IntEnum):
    """Why the vehicle's MCU last reset (the boot telemetry reports on), from its MCUSR bits.

    When several bits are set the firmware reports (board/watchdog.h `reset_code_of`): POWER_ON
    if the power-up flag is among them (a power-up sets the others on the way), else WATCHDOG >
    BROWN_OUT > EXTERNAL; a restart with no bit set (a jump to 0) reports POWER_ON.
    """

    POWER_ON = 0  # power-up (or no reset flag at all)
    EXTERNAL = 1  # the reset pin (the reset button, a programmer, the USB serial's DTR)
    BROWN_OUT = 2  # the supply dipped below the brown-out level (battery sag under load?)
    WATCHDOG = 3  # the hardware watchdog: the firmware's loop stopped completing iterations


@dataclass(frozen=True)
class Heartbeat:
    """Liveness beacon ("I am alive"), sent both ways about once a second."""

    uptime_s: float  # sender's clock since its start [s] (ms on the wire)
    protocol_version: int = 2
    seq: int = 0


@dataclass(frozen=True)
class Telemetry:
    """Vehicle → ground status, mirroring firmware_emu's `AutopilotStatus` plus link counters.

    Angles IMU frame [rad], rates [rad/s], pulses [µs], times on the vehicle's clock [s].
    """

    t: float  # vehicle clock when the snapshot was taken [s]
    mode: VehicleMode
    led_on: bool
    calibration_remaining_s: float  # [s]
    armed: bool
    failsafe: Failsafe
    attitude: tuple[float, float, float]  # (roll, pitch, yaw) estimate [rad]
    rates: tuple[float, float, float]  # calibrated (p, q, r) [rad/s]
    pulses_us: tuple[float, float, float, float]  # last motor outputs [µs]
    loop_rate_hz: float  # control-loop iterations per second, measured [Hz]
    frames_good: int  # setpoint-direction frames decoded (wraps at 2^16 on the wire)
    frames_bad: int  # frames rejected (bad CRC/length/id/range; wraps at 2^16)
    bytes_skipped: int  # bytes discarded while hunting for frames (wraps at 2^16)
    last_seq: int | None  # seq of the last setpoint applied; None before the first
    last_seq_t: float | None  # vehicle clock when it was applied [s]
    seq: int = 0  # telemetry frame counter
    reset_cause: ResetCause = ResetCause.POWER_ON  # why the vehicle's MCU last reset
