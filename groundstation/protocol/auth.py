"""Authenticated v2 frames: sealing (the ground) and checking (the vehicle). Pure.

Spec: firmware/PROTOCOL.md "Authenticated frames"; the C twin is firmware/core/auth.cpp. An
authenticated frame is a v2 frame of a known id with `AUTH_FLAG` set in the id byte and 8
bytes after the payload, a uint32 counter and the first 4 bytes of a Chaskey-12 tag::

    sync | len = N+8 | id|0x80 | seq | payload (N) | counter (4, LE) | tag (4) | crc (2)

The tag covers frame bytes 2 … 7+N (id, seq, payload, counter; one Chaskey block for a set
point) under the vehicle's radio key, `radio_key(secret, vehicle)`, derived from the key file
and the vehicle's name, so a frame sealed for quad1 fails on quad2 even with one key file for
both. A frame is accepted when the tag verifies and the counter is above the highest accepted
(`Verifier.highest`, RAM only; at boot the floor provisioned with the key).

The ground's counter: `start_counter(created, now)` = 64 ticks per second since the key's
creation, then +1 per frame. The ground seals at most ~52 frames/s per vehicle, fewer than 64,
so a restarted ground station starts above every counter it used before without keeping any
state, and a uint32 lasts 2.1 years per key (`ProtocolError` past that: make a new key).
"""

from __future__ import annotations

import enum
import hmac
import math
import struct
from typing import Protocol

from groundstation.protocol.chaskey import Chaskey
from groundstation.protocol.crc import crc16
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.v2 import (
    CRC_LEN,
    MAX_PAYLOAD,
    SYNC,
    Message,
    encode_payload,
)

AUTH_FLAG = 0x80
COUNTER_LEN = 4
TAG_LEN = 4
AUTH_LEN = COUNTER_LEN + TAG_LEN
TICK_HZ = 64  # counter ticks per second of the key's age (start_counter)
COUNTER_MAX = 2**32 - 1
RADIO_KEY_LEN = 16
RECORD_MAGIC = b"QLA1"
RECORD_LEN = 26  # magic, key, floor, crc (firmware/core/auth.h)
_U32 = struct.Struct("<I")


class SecretLike(Protocol):
    def subkey(self, purpose: str, size: int = 16) -> bytes: ...


class TagVerdict(enum.IntEnum):
    OK = 0
    BAD_TAG = 1  # forged, wrong key or vehicle, or altered with a good CRC
    STALE = 2  # a genuine frame whose counter is not above the highest accepted (a replay)


def radio_key(secret: SecretLike, vehicle: str) -> bytes:
    """The 16-byte MAC key of `vehicle`'s radio, from its key file's `Secret`."""
    return secret.subkey(f"radio/{vehicle}", RADIO_KEY_LEN)


def start_counter(created_unix_s: float, now_unix_s: float) -> int:
    """The ground's first counter for a key created at `created_unix_s` (see the module doc)."""
    ticks = math.floor((now_unix_s - created_unix_s) * TICK_HZ)
    if ticks > COUNTER_MAX - 2**24:
        raise ProtocolError(
            "this radio key is too old for its 32-bit frame counter (2.1 years at 64 ticks/s): "
            "make a new key (groundstation keys new VEH --force) and provision the vehicle again"
        )
    return max(1, ticks)


def seal_frame(mac: Chaskey, msg_id: int, seq: int, payload: bytes, counter: int) -> bytes:
    """The authenticated frame of (`msg_id`, `seq`, `payload`) with `counter`."""
    if len(payload) + AUTH_LEN > MAX_PAYLOAD:
        raise ProtocolError(f"payload of {len(payload)} bytes is too long to authenticate")
    if not 0 <= counter <= COUNTER_MAX:
        raise ProtocolError(f"frame counter {counter} is outside uint32")
    covered = bytes((msg_id & 0x7F | AUTH_FLAG, seq & 0xFF)) + payload + _U32.pack(counter)
    body = bytes((len(payload) + AUTH_LEN,)) + covered + mac.tag(covered)[:TAG_LEN]
    return bytes((SYNC,)) + body + crc16(body).to_bytes(2, "little")


class Verifier:
    """The vehicle's side: its key and the highest counter accepted since boot."""

    def __init__(self, key: bytes, floor: int = 0) -> None:
        self._mac = Chaskey(key)
        self.highest = floor

    def __repr__(self) -> str:
        return f"Verifier(highest={self.highest}, key=<hidden>)"

    def check(self, frame: bytes | bytearray | memoryview) -> TagVerdict:
        """Check an authenticated frame (sync to CRC; the CRC already checked): the tag first,
        then the counter; on OK the counter becomes the highest accepted."""
        f = bytes(frame)
        end = len(f) - CRC_LEN - TAG_LEN
        if not hmac.compare_digest(self._mac.tag(f[2:end])[:TAG_LEN], f[end : end + TAG_LEN]):
            return TagVerdict.BAD_TAG
        (counter,) = _U32.unpack_from(f, end - COUNTER_LEN)
        if counter <= self.highest:
            return TagVerdict.STALE
        self.highest = counter
        return TagVerdict.OK


class AuthEncoder:
    """The ground's encoder for one authenticated vehicle: each message sealed with the next
    counter (from `start`, see `start_counter`). ``allowed``: the message types it sends."""

    def __init__(self, key: bytes, start: int, allowed: tuple[type, ...] | None = None) -> None:
        self._mac = Chaskey(key)
        self.counter = start - 1  # the last counter used
        self.allowed = allowed

    def __repr__(self) -> str:
        return f"AuthEncoder(counter={self.counter}, key=<hidden>)"

    def encode(self, message: Message) -> bytes:
        if self.allowed is not None and not isinstance(message, self.allowed):
            names = ", ".join(t.__name__ for t in self.allowed)
            raise ProtocolError(
                f"this side does not send {type(message).__name__}; it sends {names}"
            )
        if self.counter >= COUNTER_MAX:
            raise ProtocolError("the frame counter is exhausted: make and provision a new key")
        msg_id, seq, payload = encode_payload(message)
        self.counter += 1
        return seal_frame(self._mac, msg_id, seq, payload, self.counter)


def eeprom_record(key: bytes, floor: int) -> bytes:
    """The vehicle's EEPROM key record (firmware/core/auth.h): magic, key, floor, CRC."""
    if len(key) != RADIO_KEY_LEN:
        raise ProtocolError(f"a radio key is {RADIO_KEY_LEN} bytes")
    body = RECORD_MAGIC + key + _U32.pack(floor)
    return body + crc16(body).to_bytes(2, "little")
