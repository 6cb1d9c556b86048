"""Wire formats shared by the ground station and the firmware twin (spec: firmware/PROTOCOL.md).

Modules: v1.py and v2.py (framings), parser.py (the v2 stream decoder), codecs.py (per side),
auth.py (authenticated v2 frames: `AuthEncoder` seals on the ground, `Verifier` checks on the
vehicle; optional per vehicle) with chaskey.py (its MAC), messages.py, scaling.py, crc.py.
"""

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
