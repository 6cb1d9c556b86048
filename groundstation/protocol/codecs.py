"""Encoders and decoders per protocol and side, as the ground station and the twin use them.

Ground station: encodes SETPOINT, COMMAND, HEARTBEAT; decodes TELEMETRY, ACK, HEARTBEAT.
Vehicle: the reverse. v1 has no downlink, so in v1 the vehicle has no encoder and the ground
station no decoder (`Codec` holds None there).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

from groundstation.protocol.auth import AuthEncoder, Verifier
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import Command, CommandAck, Heartbeat, Setpoint, Telemetry
from groundstation.protocol.parser import ground_decoder, vehicle_decoder
from groundstation.protocol.v1 import V1Decoder, V1Encoder
from groundstation.protocol.v2 import Message, encode

Side = Literal["ground", "vehicle"]
GROUND_SENDS: tuple[type, ...] = (Setpoint, Command, Heartbeat)
VEHICLE_SENDS: tuple[type, ...] = (Telemetry, CommandAck, Heartbeat)


class Encoder(Protocol):
    def encode(self, message: Message) -> bytes: ...


class Decoder(Protocol):
    def feed(self, data: bytes) -> Sequence[object]: ...


class V2Encoder:
    """v2 frames for the message types one side sends (``allowed``; default: all)."""

    def __init__(self, allowed: tuple[type, ...] | None = None) -> None:
        self.allowed = allowed

    def encode(self, message: Message) -> bytes:
        if self.allowed is not None and not isinstance(message, self.allowed):
            names = ", ".join(t.__name__ for t in self.allowed)
            raise ProtocolError(
                f"this side does not send {type(message).__name__}; it sends {names}"
            )
        return encode(message)


def ground_encoder() -> V2Encoder:
    return V2Encoder(GROUND_SENDS)


def vehicle_encoder() -> V2Encoder:
    return V2Encoder(VEHICLE_SENDS)


@dataclass
class Codec:
    """What one side uses on one link: None where the protocol has nothing to carry."""

    encoder: Encoder | None
    decoder: Decoder | None


def codec_for(protocol: str, side: Side, auth: AuthEncoder | Verifier | None = None) -> Codec:
    """Fresh encoder and decoder for ``protocol`` ("v1" or "v2") and ``side``. ``auth``
    (v2 only; auth.py): the ground's `AuthEncoder` seals what it sends, the vehicle's
    `Verifier` makes its decoder take authenticated frames only."""
    if auth is not None and protocol != "v2":
        raise ProtocolError("authenticated frames need protocol 'v2'")
    if protocol == "v2":
        if side == "ground":
            if auth is not None and not isinstance(auth, AuthEncoder):
                raise ProtocolError("the ground side seals frames: give it an AuthEncoder")
            return Codec(auth or ground_encoder(), ground_decoder())
        if side == "vehicle":
            if auth is not None and not isinstance(auth, Verifier):
                raise ProtocolError("the vehicle side checks frames: give it a Verifier")
            return Codec(vehicle_encoder(), vehicle_decoder(auth))
    elif protocol == "v1":
        if side == "ground":
            return Codec(V1Encoder(), None)
        if side == "vehicle":
            return Codec(None, V1Decoder())
    else:
        raise ProtocolError(f"unknown protocol {protocol!r}; choose 'v1' or 'v2'")
    raise ProtocolError(f"unknown side {side!r}; choose 'ground' or 'vehicle'")
