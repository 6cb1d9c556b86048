"""Wire formats shared by the ground station and the firmware twin."""

from groundstation.protocol.messages import Command, CommandAck, CommandKind, Setpoint

__all__ = ["Command", "CommandAck", "CommandKind", "Setpoint"]
