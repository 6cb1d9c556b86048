"""Wire formats shared by the ground station and the firmware twin (spec: firmware/PROTOCOL.md)."""

from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import (
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Heartbeat,
    ResetCause,
    Setpoint,
    Telemetry,
    VehicleMode,
)

__all__ = [
    "AckReason",
    "Command",
    "CommandAck",
    "CommandKind",
    "Failsafe",
    "Heartbeat",
    "ProtocolError",
    "ResetCause",
    "Setpoint",
    "Telemetry",
    "VehicleMode",
]
