"""The C v1/v2 stream decoders: ``feed(bytes) -> list[Message]``, ``flush()``, ``counters``
(a groundstation ParserCounters), ``pending``; messages are rebuilt with the protocol
package's own scaling from the integers the C decoder produced (`message_from_words`).
"""

from __future__ import annotations

import ctypes as ct
from collections.abc import Sequence

from groundstation.protocol import v2
from groundstation.protocol.counters import ParserCounters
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
from groundstation.protocol.scaling import angle_from_counts
from qlcore.lib import core
from qlcore.structs import Counters


def message_from_words(w: Sequence[int], v1_units: bool = False) -> object:
    """The protocol package's Message for one decoded C message (its integer fields)."""
    mid, seq, f = w[0], w[1], w[2:]
    a = angle_from_counts
    if mid == v2.MsgId.SETPOINT:
        if v1_units:  # v1: whole degrees and µs, seq 0 (the C side scaled them by 100 and 10)
            import math

            r = math.radians
            return Setpoint(
                r(f[0] // 100), r(f[1] // 100), r(f[2] // 100), float(f[3] // 10), r(f[4] // 100), 0
            )
        return Setpoint(
            a(f[0], v2.CDEG),
            a(f[1], v2.CDEG),
            a(f[2], v2.CDEG),
            f[3] / v2.DUS,
            a(f[4], v2.CDEG),
            seq,
        )
    if mid == v2.MsgId.COMMAND:
        return Command(CommandKind(f[0]), seq)
    if mid == v2.MsgId.ACK:
        code = AckReason(f[2])
        return CommandAck(CommandKind(f[0]), seq, bool(f[1]), ACK_REASON_TEXT[code], code)
    if mid == v2.MsgId.HEARTBEAT:
        return Heartbeat((f[0] & 0xFFFFFFFF) / 1000.0, f[1], seq)
    if mid == v2.MsgId.TELEMETRY:
        t_ms = f[0] & 0xFFFFFFFF
        flags = f[2]
        has = bool(flags & v2.FLAG_HAS_SEQ)
        return Telemetry(
            t=t_ms / 1000.0,
            mode=VehicleMode(f[1]),
            led_on=bool(flags & v2.FLAG_LED),
            calibration_remaining_s=f[4] / v2.CAL_REMAINING_PER_S,
            armed=bool(flags & v2.FLAG_ARMED),
            failsafe=Failsafe(f[3]),
            attitude=(a(f[5], v2.CDEG), a(f[6], v2.CDEG), a(f[7], v2.CDEG)),
            rates=(a(f[8], v2.DDEG_S), a(f[9], v2.DDEG_S), a(f[10], v2.DDEG_S)),
            pulses_us=(f[11] / v2.DUS, f[12] / v2.DUS, f[13] / v2.DUS, f[14] / v2.DUS),
            loop_rate_hz=f[15] / v2.LOOP_RATE_PER_HZ,
            frames_good=f[16],
            frames_bad=f[17],
            bytes_skipped=f[18],
            last_seq=f[19] if has else None,
            last_seq_t=(t_ms - f[20]) / 1000.0 if has else None,
            seq=seq,
            reset_cause=ResetCause((flags & v2.FLAG_RESET_MASK) >> v2.FLAG_RESET_SHIFT),
        )
    raise ValueError(f"C decoder returned unknown id {mid}")


class _Decoder:
    _prefix = ""
    _kind = 0
    _v1 = False

    def __init__(self, cap: int = 256) -> None:
        self.c = core()
        self.buf = self.c.alloc(self._kind)
        self._cap = cap
        self._out = (ct.c_int32 * (cap * self.c.msg_words))()
        self._feed = getattr(self.c.lib, f"ql_host_{self._prefix}_feed")
        self._flush = getattr(self.c.lib, f"ql_host_{self._prefix}_flush")
        self._counters = getattr(self.c.lib, f"ql_host_{self._prefix}_counters")
        self._pending = getattr(self.c.lib, f"ql_host_{self._prefix}_pending")

    def _collect(self, n: int) -> list[object]:
        if n > self._cap:
            raise RuntimeError(f"{n} messages in one call; raise cap (is {self._cap})")
        w = self.c.msg_words
        raw = self._out[: n * w]
        return [message_from_words(raw[i * w : (i + 1) * w], self._v1) for i in range(n)]

    def feed(self, data: bytes) -> list[object]:
        data = bytes(data)
        return self._collect(self._feed(self.buf, data, len(data), self._out, self._cap))

    def flush(self) -> list[object]:
        return self._collect(self._flush(self.buf, self._out, self._cap))

    @property
    def counters(self) -> ParserCounters:
        c = Counters()
        self._counters(self.buf, ct.byref(c))
        return c.to_py()

    @property
    def pending(self) -> int:
        return int(self._pending(self.buf))


class CoreV2Decoder(_Decoder):
    """The C v2 decoder; ``accept``: message ids taken (default: all known)."""

    _prefix = "v2"
    _kind = 0

    def __init__(
        self,
        accept: Sequence[int] | frozenset[int] | None = None,
        cap: int = 256,
        auth: tuple[bytes, int] | None = None,
    ) -> None:
        super().__init__(cap)
        ids = list(v2.MsgId) if accept is None else list(accept)
        mask = 0
        for i in ids:
            if int(i) < 32:
                mask |= 1 << int(i)
        self.c.lib.ql_host_v2_init(self.buf, mask)
        self._auth = None
        if auth is not None:  # (radio key, counter floor): authenticated frames only
            self._auth = self.c.alloc(8)
            self.c.lib.ql_host_v2_set_auth(self.buf, self._auth, bytes(auth[0]), auth[1])

    @property
    def auth_highest(self) -> int:
        """The highest counter accepted (the floor before any); 0 without authentication."""
        return 0 if self._auth is None else int(self.c.lib.ql_host_auth_highest(self._auth))


class CoreV1Decoder(_Decoder):
    _prefix = "v1"
    _kind = 1
    _v1 = True

    def __init__(self, cap: int = 256) -> None:
        super().__init__(cap)
        self.c.lib.ql_host_v1_init(self.buf)


def seal_frame(key: bytes, msg_id: int, seq: int, payload: bytes, counter: int) -> bytes:
    """The C core's authenticated frame (core/auth.h ql_auth_build_frame)."""
    out = (ct.c_uint8 * 64)()
    n = core().lib.ql_host_auth_build_frame(
        bytes(key), msg_id, seq & 0xFF, bytes(payload), len(payload), counter, out
    )
    return bytes(out[:n])


def chaskey(key: bytes, message: bytes, rounds: int = 12) -> bytes:
    """The C core's 16-byte Chaskey tag (core/mac.h)."""
    out = (ct.c_uint8 * 16)()
    core().lib.ql_host_chaskey(bytes(key), rounds, bytes(message), len(message), out)
    return bytes(out)


def siphash24(key: bytes, message: bytes) -> int:
    """The C core's SipHash-2-4 (core/mac.h), as the uint64 the paper prints."""
    return int(core().lib.ql_host_siphash24(bytes(key), bytes(message), len(message)))
