"""v2: our framing. Message layouts, encoding, and payload decoding (spec: firmware/PROTOCOL.md).

Frame (all multi-byte fields little-endian)::

    0       sync      0xA5
    1       len       payload length N (0…MAX_PAYLOAD)
    2       id        message id (`MsgId`)
    3       seq       sequence number, uint8, wraps
    4…3+N   payload
    4+N     crc       uint16, CRC-16/CCITT-FALSE over bytes 1…3+N (len, id, seq, payload)

Overhead 6 bytes; a setpoint frame is 16. The streaming state machine is in `parser.py`.
"""

from __future__ import annotations

import enum
import math
import struct

from groundstation.protocol.crc import crc16
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import (
    ACK_REASON_TEXT,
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
from groundstation.protocol.scaling import (
    angle_from_counts,
    clamped,
    clamped_angle,
    require_finite,
    wrapped_angle,
)

PROTOCOL_VERSION = 2
SYNC = 0xA5
HEADER_LEN = 4  # sync, len, id, seq
CRC_LEN = 2
OVERHEAD = HEADER_LEN + CRC_LEN
MAX_PAYLOAD = 48  # bytes; larger length bytes are rejected (bounds the parser's buffer)
MAX_FRAME = OVERHEAD + MAX_PAYLOAD

Message = Setpoint | Command | CommandAck | Heartbeat | Telemetry


class MsgId(enum.IntEnum):
    """Message ids, chosen so that any two (len, id) header pairs differ in >= 4 bits: up to
    three bit errors in a header give a length/id mismatch, never another valid header."""

    SETPOINT = 0x01  # ground → vehicle
    COMMAND = 0x02  # ground → vehicle
    HEARTBEAT = 0x05  # both ways
    TELEMETRY = 0x08  # vehicle → ground
    ACK = 0x0C  # vehicle → ground


# Scales: counts per unit.
CDEG = 100  # angles: counts per degree (0.01°)
DDEG_S = 10  # rates: counts per deg/s (0.1 °/s)
DUS = 10  # pulses: counts per µs (0.1 µs)
TILT_LIMIT_DEG = 90.0  # setpoint roll/pitch and telemetry pitch clamp [deg]
THRUST_MIN_US = 500.0  # setpoint thrust wire range [µs]
THRUST_MAX_US = 2500.0
PULSE_MAX_US = 2500.0  # telemetry motor pulse range 0…this [µs]
CAL_REMAINING_PER_S = 100  # calibration time left: 10 ms counts
LOOP_RATE_PER_HZ = 10  # loop rate: 0.1 Hz counts
FLAG_LED, FLAG_ARMED, FLAG_HAS_SEQ = 0x01, 0x02, 0x04
FLAG_RESET_SHIFT = 3  # flags bits 3-4: the `ResetCause` of the current boot
FLAG_RESET_MASK = 0x03 << FLAG_RESET_SHIFT
FLAGS_KNOWN = FLAG_LED | FLAG_ARMED | FLAG_HAS_SEQ | FLAG_RESET_MASK  # bits 5-7 reserved (0)

_SETPOINT = struct.Struct("<hhhHh")  # roll, pitch, yaw [cdeg], thrust [0.1 µs], yaw_mocap
_COMMAND = struct.Struct("<B")  # kind
_ACK = struct.Struct("<BBB")  # kind, accepted, reason
_HEARTBEAT = struct.Struct("<IB")  # uptime [ms], protocol version
# t [ms], mode, flags, failsafe, cal left [10 ms], roll pitch yaw [cdeg], p q r [0.1 °/s],
# 4 pulses [0.1 µs], loop rate [0.1 Hz], frames good, frames bad, bytes skipped, last seq,
# last seq age [ms]
_TELEMETRY = struct.Struct("<IBBBH3h3h4HH3HBH")

PAYLOAD_LEN: dict[int, int] = {
    MsgId.SETPOINT: _SETPOINT.size,
    MsgId.COMMAND: _COMMAND.size,
    MsgId.ACK: _ACK.size,
    MsgId.HEARTBEAT: _HEARTBEAT.size,
    MsgId.TELEMETRY: _TELEMETRY.size,
}
assert max(PAYLOAD_LEN.values()) <= MAX_PAYLOAD


def frame_len(msg_id: MsgId) -> int:
    """Total bytes of a frame of ``msg_id`` on the wire."""
    return OVERHEAD + PAYLOAD_LEN[msg_id]


def build_frame(msg_id: int, seq: int, payload: bytes) -> bytes:
    """Sync, header, payload and CRC around ``payload``."""
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f"payload of {len(payload)} bytes exceeds MAX_PAYLOAD={MAX_PAYLOAD}")
    body = bytes((len(payload), msg_id & 0xFF, seq & 0xFF)) + payload
    return bytes((SYNC,)) + body + crc16(body).to_bytes(2, "little")


# --------------------------------------------------------------------------- encoding
def _ms_u32(t: float, what: str) -> int:
    """Clock [s] as uint32 milliseconds: negative → 0, wraps after 49.7 days."""
    v = require_finite(t, what)
    return 0 if v <= 0.0 else math.floor(v * 1000.0 + 0.5) % 2**32


def ack_reason_code(ack: CommandAck) -> AckReason:
    """The wire code for ``ack``: its ``reason_code``, else classified from its text."""
    if ack.reason_code is not None:
        return AckReason(ack.reason_code)
    text = ack.reason.strip().lower()
    if not text:
        return AckReason.NONE
    for prefix, code in (
        ("calibrating", AckReason.CALIBRATING),
        ("armed:", AckReason.ARMED),
        ("thrust", AckReason.THRUST_TOO_HIGH),
        ("already armed", AckReason.ALREADY_ARMED),
        ("unknown command", AckReason.UNKNOWN_COMMAND),
    ):
        if text.startswith(prefix):
            return code
    return AckReason.OTHER


def _kind(kind: object) -> CommandKind:
    if isinstance(kind, int) and kind in CommandKind._value2member_map_:
        return CommandKind(kind)
    raise ProtocolError(
        f"command kind {kind!r} has no wire code; use one of {[k.name for k in CommandKind]}"
    )


def _reset_cause(cause: object) -> ResetCause:
    if isinstance(cause, int) and cause in ResetCause._value2member_map_:
        return ResetCause(cause)
    raise ProtocolError(
        f"telemetry reset_cause {cause!r} has no wire code; use one of "
        f"{[c.name for c in ResetCause]}"
    )


def encode_payload(message: Message) -> tuple[MsgId, int, bytes]:
    """(id, seq, payload bytes) of ``message``; ProtocolError if it cannot be carried."""
    if isinstance(message, Setpoint):
        payload = _SETPOINT.pack(
            clamped_angle(message.roll, CDEG, TILT_LIMIT_DEG, "setpoint roll"),
            clamped_angle(message.pitch, CDEG, TILT_LIMIT_DEG, "setpoint pitch"),
            wrapped_angle(message.yaw, CDEG, "setpoint yaw"),
            clamped(
                message.thrust_us,
                DUS,
                int(THRUST_MIN_US * DUS),
                int(THRUST_MAX_US * DUS),
                "setpoint thrust_us",
            ),
            wrapped_angle(message.yaw_mocap, CDEG, "setpoint yaw_mocap"),
        )
        return MsgId.SETPOINT, message.seq, payload
    if isinstance(message, Command):
        return MsgId.COMMAND, message.seq, _COMMAND.pack(_kind(message.kind))
    if isinstance(message, CommandAck):
        payload = _ACK.pack(
            _kind(message.kind), int(bool(message.accepted)), ack_reason_code(message)
        )
        return MsgId.ACK, message.seq, payload
    if isinstance(message, Heartbeat):
        up_ms = _ms_u32(message.uptime_s, "heartbeat uptime_s")
        payload = _HEARTBEAT.pack(up_ms, message.protocol_version & 0xFF)
        return MsgId.HEARTBEAT, message.seq, payload
    if isinstance(message, Telemetry):
        return MsgId.TELEMETRY, message.seq, _telemetry_payload(message)
    raise ProtocolError(
        f"{type(message).__name__} has no v2 encoding; "
        "expected Setpoint, Command, CommandAck, Heartbeat or Telemetry"
    )


def _telemetry_payload(m: Telemetry) -> bytes:
    t = require_finite(m.t, "telemetry t")
    t_ms = _ms_u32(t, "telemetry t")
    if len(m.pulses_us) != 4:
        raise ProtocolError(f"telemetry carries 4 motor pulses, got {len(m.pulses_us)}")
    flags = (FLAG_LED if m.led_on else 0) | (FLAG_ARMED if m.armed else 0)
    flags |= _reset_cause(m.reset_cause) << FLAG_RESET_SHIFT
    seq, age = 0, 0
    if m.last_seq is not None:
        flags |= FLAG_HAS_SEQ
        seq = m.last_seq & 0xFF
        if m.last_seq_t is not None:
            age = clamped(t - m.last_seq_t, 1000.0, 0, 0xFFFF, "telemetry last_seq_t")
    roll, pitch, yaw = m.attitude
    pulse_hi = int(PULSE_MAX_US * DUS)
    return _TELEMETRY.pack(
        t_ms,
        _MODES.get(m.mode) or VehicleMode(m.mode),  # the member (a wrong value: as before)
        flags,
        _FAILSAFES.get(m.failsafe) or Failsafe(m.failsafe),
        clamped(m.calibration_remaining_s, CAL_REMAINING_PER_S, 0, 0xFFFF, "calibration_remaining"),
        wrapped_angle(roll, CDEG, "telemetry roll"),
        clamped_angle(pitch, CDEG, TILT_LIMIT_DEG, "telemetry pitch"),
        wrapped_angle(yaw, CDEG, "telemetry yaw"),
        *(clamped(math.degrees(w), DDEG_S, -32767, 32767, "telemetry rate") for w in m.rates),
        *(clamped(p, DUS, 0, pulse_hi, "telemetry pulse") for p in m.pulses_us),
        clamped(m.loop_rate_hz, LOOP_RATE_PER_HZ, 0, 0xFFFF, "telemetry loop_rate_hz"),
        m.frames_good & 0xFFFF,
        m.frames_bad & 0xFFFF,
        m.bytes_skipped & 0xFFFF,
        seq,
        age,
    )


def encode(message: Message) -> bytes:
    """The complete v2 frame for ``message`` (its ``seq`` modulo 256 goes in the header)."""
    msg_id, seq, payload = encode_payload(message)
    return build_frame(msg_id, seq, payload)


# --------------------------------------------------------------------------- decoding
def _angle_ok(v: int, limit_deg: float) -> bool:
    return -limit_deg * CDEG <= v <= limit_deg * CDEG


def decode_payload(msg_id: int, seq: int, payload: bytes) -> Message | None:
    """The message in an intact frame, or None if a field is outside its wire range.

    ``payload`` must have the length `PAYLOAD_LEN[msg_id]` (the parser checks it first).
    """
    if msg_id == MsgId.SETPOINT:
        roll, pitch, yaw, thrust, yaw_m = _SETPOINT.unpack(payload)
        if not (
            _angle_ok(roll, TILT_LIMIT_DEG)
            and _angle_ok(pitch, TILT_LIMIT_DEG)
            and _angle_ok(yaw, 180.0)
            and _angle_ok(yaw_m, 180.0)
            and THRUST_MIN_US * DUS <= thrust <= THRUST_MAX_US * DUS
        ):
            return None
        a = angle_from_counts
        return Setpoint(
            a(roll, CDEG), a(pitch, CDEG), a(yaw, CDEG), thrust / DUS, a(yaw_m, CDEG), seq
        )
    if msg_id == MsgId.COMMAND:
        (kind,) = _COMMAND.unpack(payload)
        if kind not in CommandKind._value2member_map_:
            return None
        return Command(CommandKind(kind), seq)
    if msg_id == MsgId.ACK:
        kind, accepted, reason = _ACK.unpack(payload)
        if (
            kind not in CommandKind._value2member_map_
            or accepted > 1
            or reason not in AckReason._value2member_map_
        ):
            return None
        code = AckReason(reason)
        return CommandAck(CommandKind(kind), seq, bool(accepted), ACK_REASON_TEXT[code], code)
    if msg_id == MsgId.HEARTBEAT:
        up_ms, version = _HEARTBEAT.unpack(payload)
        return Heartbeat(up_ms / 1000.0, version, seq)
    if msg_id == MsgId.TELEMETRY:
        return _telemetry(seq, payload)
    return None


_MODES = VehicleMode._value2member_map_  # value → member: `VehicleMode(v)` without the call
_FAILSAFES = Failsafe._value2member_map_
_RESETS = ResetCause._value2member_map_


def _telemetry(seq: int, payload: bytes) -> Telemetry | None:
    (t_ms, mode, flags, failsafe, cal, roll, pitch, yaw, p, q, r, m1, m2, m3, m4, rate, good,
     bad, skipped, last_seq, age) = _TELEMETRY.unpack(payload)  # fmt: skip
    pulse_hi = PULSE_MAX_US * DUS
    if (
        mode not in _MODES
        or failsafe not in _FAILSAFES
        or flags & ~FLAGS_KNOWN
        or not (
            _angle_ok(roll, 180.0) and _angle_ok(pitch, TILT_LIMIT_DEG) and _angle_ok(yaw, 180.0)
        )
        or max(m1, m2, m3, m4) > pulse_hi
        or (not flags & FLAG_HAS_SEQ and (last_seq or age))
    ):
        return None
    a = angle_from_counts
    has_seq = bool(flags & FLAG_HAS_SEQ)
    return Telemetry(
        t=t_ms / 1000.0,
        mode=_MODES[mode],  # type: ignore[arg-type]
        led_on=bool(flags & FLAG_LED),
        calibration_remaining_s=cal / CAL_REMAINING_PER_S,
        armed=bool(flags & FLAG_ARMED),
        failsafe=_FAILSAFES[failsafe],  # type: ignore[arg-type]
        attitude=(a(roll, CDEG), a(pitch, CDEG), a(yaw, CDEG)),
        rates=(a(p, DDEG_S), a(q, DDEG_S), a(r, DDEG_S)),
        pulses_us=(m1 / DUS, m2 / DUS, m3 / DUS, m4 / DUS),
        loop_rate_hz=rate / LOOP_RATE_PER_HZ,
        frames_good=good,
        frames_bad=bad,
        bytes_skipped=skipped,
        last_seq=last_seq if has_seq else None,
        last_seq_t=(t_ms - age) / 1000.0 if has_seq else None,
        seq=seq,
        reset_cause=_RESETS[(flags & FLAG_RESET_MASK) >> FLAG_RESET_SHIFT],  # type: ignore[arg-type]
    )
