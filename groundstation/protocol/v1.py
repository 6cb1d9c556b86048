"""v1: the thesis's setpoint packet (THESIS-NOTES §5), byte order and yaw units fixed.

Nine bytes, little-endian (the AVR's native order, so the firmware can ``memcpy`` the packet
into a packed struct, and what an ``lsb | msb << 8`` read routine expects)::

    0  roll        int8    [deg]  ±20 (clamped on encode)
    1  pitch       int8    [deg]  ±20
    2  yaw         int16   [deg]  wrapped to [-180, 180)
    4  thrust      uint16  [µs]   1000…2000 (clamped on encode)
    6  yaw_mocap   int16   [deg]  wrapped to [-180, 180)
    8  end byte    0xFF

Yaw is in whole degrees, like roll and pitch: int16 is the smallest type that holds ±180°, the
thesis names no other unit, and the narrow range is what lets the receiver tell a real packet
from a misaligned window. v1 is setpoint-only (the thesis sends nothing back): telemetry,
commands and heartbeats need v2.

The end byte is not unique (roll −1° is 0xFF, thrust 1279 µs has low byte 0xFF), so the
decoder is a sliding 9-byte window: it accepts a window whose last byte is 0xFF and whose
fields are all in range, then starts an empty window. It has no checksum: a corrupted packet
whose fields stay in range is accepted (firmware/PROTOCOL.md gives the measured rate).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import Setpoint
from groundstation.protocol.scaling import clamped, clamped_angle, wrapped_angle

FRAME_LEN = 9
END_BYTE = 0xFF
TILT_LIMIT_DEG = 20  # roll, pitch wire range ±[deg]
YAW_LIMIT_DEG = 180  # decoder accepts |yaw| <= this [deg]
THRUST_MIN_US = 1000
THRUST_MAX_US = 2000

_LAYOUT = struct.Struct("<bbhHhB")
assert _LAYOUT.size == FRAME_LEN


def encode_setpoint(sp: Setpoint) -> bytes:
    """The 9-byte v1 packet for ``sp`` (seq is not carried). ProtocolError if a field is NaN/inf."""
    return _LAYOUT.pack(
        clamped_angle(sp.roll, 1, TILT_LIMIT_DEG, "setpoint roll"),
        clamped_angle(sp.pitch, 1, TILT_LIMIT_DEG, "setpoint pitch"),
        wrapped_angle(sp.yaw, 1, "setpoint yaw"),
        clamped(sp.thrust_us, 1.0, THRUST_MIN_US, THRUST_MAX_US, "setpoint thrust_us"),
        wrapped_angle(sp.yaw_mocap, 1, "setpoint yaw_mocap"),
        END_BYTE,
    )


def _plausible(roll: int, pitch: int, yaw: int, thrust: int, yaw_mocap: int) -> bool:
    return (
        -TILT_LIMIT_DEG <= roll <= TILT_LIMIT_DEG
        and -TILT_LIMIT_DEG <= pitch <= TILT_LIMIT_DEG
        and -YAW_LIMIT_DEG <= yaw <= YAW_LIMIT_DEG
        and THRUST_MIN_US <= thrust <= THRUST_MAX_US
        and -YAW_LIMIT_DEG <= yaw_mocap <= YAW_LIMIT_DEG
    )


def _setpoint(roll: int, pitch: int, yaw: int, thrust: int, yaw_mocap: int) -> Setpoint:
    r = math.radians
    return Setpoint(r(roll), r(pitch), r(yaw), float(thrust), r(yaw_mocap), seq=0)


def decode_setpoint(frame: bytes) -> Setpoint:
    """Strict decode of exactly one v1 packet; ProtocolError says what is wrong."""
    if len(frame) != FRAME_LEN:
        raise ProtocolError(f"a v1 packet is {FRAME_LEN} bytes, got {len(frame)}")
    roll, pitch, yaw, thrust, yaw_mocap, end = _LAYOUT.unpack(frame)
    if end != END_BYTE:
        raise ProtocolError(f"v1 packet must end in 0xFF, got 0x{end:02X}; is the link v2?")
    if not _plausible(roll, pitch, yaw, thrust, yaw_mocap):
        raise ProtocolError(
            f"v1 fields out of range (roll {roll}, pitch {pitch}, yaw {yaw} deg, thrust {thrust} "
            f"µs, yaw_mocap {yaw_mocap} deg); ranges: ±{TILT_LIMIT_DEG}, ±{YAW_LIMIT_DEG}, "
            f"{THRUST_MIN_US}…{THRUST_MAX_US}"
        )
    return _setpoint(roll, pitch, yaw, thrust, yaw_mocap)


class V1Encoder:
    """Ground-station side of v1: setpoints only."""

    def encode(self, message: object) -> bytes:
        if not isinstance(message, Setpoint):
            raise ProtocolError(
                f"v1 carries setpoints only, not {type(message).__name__}; "
                "use the v2 protocol for commands, heartbeats and telemetry"
            )
        return encode_setpoint(message)


class V1Decoder:
    """Vehicle side of v1: a byte-at-a-time sliding-window state machine.

    State is a fixed 9-byte window and its fill count ``n`` (C: ``uint8_t win[9]; uint8_t n``).
    Per byte: if the window is full, drop its oldest byte (counted as skipped); append the byte;
    if the window is full, ends in 0xFF and every field is in range, emit it and empty the
    window, else, if it ends in 0xFF, count it implausible. Never raises; memory is fixed.
    """

    def __init__(self) -> None:
        self._win = bytearray(FRAME_LEN)
        self._n = 0
        self.counters = ParserCounters()

    @property
    def pending(self) -> int:
        """Bytes held waiting for more input (at most FRAME_LEN)."""
        return self._n

    def reset(self) -> None:
        """Forget any partial packet (counters are kept)."""
        self._n = 0

    def flush(self) -> Sequence[Setpoint]:
        """The link went idle: drop the partial window (its bytes count as skipped)."""
        if self._n:
            self.counters.bytes_skipped += self._n
            self.counters.truncated += 1
            self._n = 0
        return []

    def feed(self, data: bytes | bytearray | memoryview) -> Sequence[Setpoint]:
        out: list[Setpoint] = []
        win = self._win
        c = self.counters
        for b in bytes(data):
            c.bytes_in += 1
            if self._n == FRAME_LEN:  # slide: drop the oldest byte
                win[0 : FRAME_LEN - 1] = win[1:FRAME_LEN]
                self._n = FRAME_LEN - 1
                c.bytes_skipped += 1
            win[self._n] = b
            self._n += 1
            if self._n == FRAME_LEN and b == END_BYTE:
                roll, pitch, yaw, thrust, yaw_mocap, _ = _LAYOUT.unpack(win)
                if _plausible(roll, pitch, yaw, thrust, yaw_mocap):
                    out.append(_setpoint(roll, pitch, yaw, thrust, yaw_mocap))
                    c.frames_ok += 1
                    self._n = 0
                else:
                    c.implausible += 1
        return out
