"""v2 streaming decoder: an explicit byte-at-a-time state machine, written to be ported to C.

Memory is two fixed buffers of MAX_FRAME bytes: ``frame`` (the candidate being collected, from
its sync byte on) and ``replay`` (bytes to re-scan after a rejected candidate). States:

    HUNT  wait for 0xA5 (other bytes: bytes_skipped += 1)
    LEN   length byte; > MAX_PAYLOAD → oversize, reject
    ID    id byte; a known id with a length other than its own → bad_length, reject
    BODY  seq, payload and CRC; when len + 6 bytes are in: check the CRC (bad → bad_crc,
          reject), then the id (unknown → unknown_id; other side's → unexpected_id), then
          the field ranges (implausible), else emit the message

With a `Verifier` (auth.py: authenticated frames, optional per vehicle) the ID state also knows
the sealed ids (id | 0x80, 8 bytes longer), and an intact frame must then pass the tag and
counter check after the id checks (auth_missing / auth_bad / auth_stale, consumed).

"Reject" = resynchronise: the candidate's sync byte is skipped and every byte after it is
re-scanned (the rest of the frame buffer, then whatever was still waiting in ``replay``), so a
corrupted or truncated frame never hides the intact frame behind it. An intact frame that is
only unwanted (unknown id, other side, out of range) is consumed, not re-scanned. Each
rejection drops at least one byte for good, so the machine never loops; ``feed`` never raises.

C port: ``while (ri < rn || have_input) { b = ri < rn ? replay[ri++] : read(); step(b); }``,
and a rejection does ``memmove(replay, frame + 1, n - 1)`` followed by the unread replay tail.
"""

from __future__ import annotations

import enum
from collections.abc import Collection, Sequence

from groundstation.protocol.auth import AUTH_FLAG, AUTH_LEN, TagVerdict, Verifier
from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.crc import crc16
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.v2 import (
    MAX_FRAME,
    MAX_PAYLOAD,
    OVERHEAD,
    PAYLOAD_LEN,
    SYNC,
    Message,
    MsgId,
    decode_payload,
)

GROUND_RECEIVES = frozenset({MsgId.TELEMETRY, MsgId.ACK, MsgId.HEARTBEAT})
VEHICLE_RECEIVES = frozenset({MsgId.SETPOINT, MsgId.COMMAND, MsgId.HEARTBEAT})


class State(enum.IntEnum):
    HUNT = 0
    LEN = 1
    ID = 2
    BODY = 3


class V2Decoder:
    """Bytes in any chunking → v2 messages; counts every error (``counters``).

    ``accept``: the message ids this side takes (default: all); see `ground_decoder` and
    `vehicle_decoder`. ``auth``: take only authenticated frames (`auth.Verifier`); counted
    ``auth_missing`` / ``auth_bad`` / ``auth_stale`` otherwise. None (default): as before.
    """

    def __init__(self, accept: Collection[int] | None = None, auth: Verifier | None = None) -> None:
        self.accept = frozenset(MsgId) if accept is None else frozenset(int(i) for i in accept)
        self.auth = auth
        self.counters = ParserCounters()
        self._frame = bytearray(MAX_FRAME)
        self._n = 0  # bytes in _frame
        self._total = 0  # expected frame length once LEN is known
        self._replay = bytearray(MAX_FRAME)
        self._ri = 0  # next replay byte
        self._rn = 0  # replay bytes held
        self.state = State.HUNT
        self._out: list[Message] = []

    @property
    def pending(self) -> int:
        """Bytes held (partial frame plus bytes waiting to be re-scanned); <= 2·MAX_FRAME."""
        return self._n + self._rn - self._ri

    def reset(self) -> None:
        """Forget any partial frame (counters are kept)."""
        self._n = self._ri = self._rn = 0
        self.state = State.HUNT

    def feed(self, data: bytes | bytearray | memoryview) -> Sequence[Message]:
        """Decode ``data``; returns the messages completed by it (possibly none).

        Equivalent to `_step` on each byte in turn, replay drained after each (tests check it);
        three shortcuts only batch what the machine would do anyway: HUNT skips to the next 0xA5
        with ``find``, a header whose length and id pass takes LEN and ID with it, and BODY
        copies a frame's bytes in one slice (and completes it when the last one is in).
        """
        self._out = []
        buf = bytes(data)
        n = len(buf)
        c = self.counters
        c.bytes_in += n
        frame = self._frame
        i = 0
        while i < n:  # the replay is empty here: every step below drains it
            st = self.state
            if st is State.HUNT:
                j = buf.find(SYNC, i)
                if j < 0:
                    c.bytes_skipped += n - i
                    break
                c.bytes_skipped += j - i
                i = j
                if j + 2 < n and self._header_ok(buf[j + 1], buf[j + 2]):
                    # sync, len and id as their three `_step`s would take them
                    frame[0:3] = buf[j : j + 3]
                    self._n = 3
                    self._total = OVERHEAD + buf[j + 1]
                    self.state = State.BODY
                    i = j + 3
                    continue
            elif st is State.BODY:
                need = self._total - self._n
                k = min(need, n - i)
                frame[self._n : self._n + k] = buf[i : i + k]
                self._n += k
                i += k
                if k == need:  # the frame's last byte: as `_step` would, check it
                    self._complete()
                    self._drain()
                continue
            self._step(buf[i])
            i += 1
            self._drain()
        out, self._out = self._out, []
        return out

    def _header_ok(self, length: int, msg_id: int) -> bool:
        """Whether LEN and ID, as `_step` checks them, let a candidate with this length and id
        byte go on to BODY (False: `_step` rejects it, or the caller lets `_step` decide)."""
        if length > MAX_PAYLOAD:
            return False
        if self.auth is not None and msg_id & AUTH_FLAG:
            base = PAYLOAD_LEN.get(msg_id & ~AUTH_FLAG)
            expected = None if base is None else base + AUTH_LEN
        else:
            expected = PAYLOAD_LEN.get(msg_id)
        return expected is None or expected == length

    def flush(self) -> Sequence[Message]:
        """The link went idle: abandon incomplete candidates, re-scan their bytes.

        Call it from the I/O shell after an inter-byte gap (e.g. 3 character times, as the
        XBee's RO packetisation timeout) so that a frame hiding behind a truncated one is
        decoded now rather than when the next bytes arrive. Each abandoned candidate counts as
        ``truncated``; returns the messages found.
        """
        self._out = []
        while self.state is not State.HUNT:
            self.counters.truncated += 1
            self._reject()
            self._drain()
        out, self._out = self._out, []
        return out

    def _drain(self) -> None:
        """Run the replay bytes through the machine (same shortcuts as `feed`)."""
        rep = self._replay
        while self._ri < self._rn:
            st = self.state
            if st is State.HUNT:
                j = rep.find(SYNC, self._ri, self._rn)
                if j < 0:
                    self.counters.bytes_skipped += self._rn - self._ri
                    self._ri = self._rn
                    return
                self.counters.bytes_skipped += j - self._ri
                self._ri = j
            elif st is State.BODY:
                k = min(self._total - self._n, self._rn - self._ri) - 1
                if k > 0:
                    self._frame[self._n : self._n + k] = rep[self._ri : self._ri + k]
                    self._n += k
                    self._ri += k
            c = rep[self._ri]
            self._ri += 1
            self._step(c)

    # ------------------------------------------------------------------ the machine
    def _step(self, b: int) -> None:
        st = self.state
        if st is State.HUNT:
            if b == SYNC:
                self._frame[0] = b
                self._n = 1
                self.state = State.LEN
            else:
                self.counters.bytes_skipped += 1
            return
        self._frame[self._n] = b
        self._n += 1
        if st is State.LEN:
            if b > MAX_PAYLOAD:
                self.counters.oversize += 1
                self._reject()
                return
            self._total = OVERHEAD + b
            self.state = State.ID
        elif st is State.ID:
            if self.auth is not None and b & AUTH_FLAG:
                base = PAYLOAD_LEN.get(b & ~AUTH_FLAG)
                expected = None if base is None else base + AUTH_LEN
            else:
                expected = PAYLOAD_LEN.get(b)
            if expected is not None and expected != self._frame[1]:
                self.counters.bad_length += 1
                self._reject()
                return
            self.state = State.BODY
        elif self._n == self._total:
            self._complete()

    def _complete(self) -> None:
        f = self._frame
        n = self._n
        c = self.counters
        if crc16(f[1 : n - 2]) != f[n - 2] | (f[n - 1] << 8):
            c.bad_crc += 1
            self._reject()
            return
        msg_id = f[2]
        self._n = 0
        self.state = State.HUNT
        sealed = self.auth is not None and msg_id & AUTH_FLAG
        if sealed:
            msg_id &= ~AUTH_FLAG
        if msg_id not in PAYLOAD_LEN:
            c.unknown_id += 1
            return
        if msg_id not in self.accept:
            c.unexpected_id += 1
            return
        end = n - 2
        if self.auth is not None:  # auth.py: unauthenticated, forged, stale frames dropped
            if not sealed:
                c.auth_missing += 1
                return
            verdict = self.auth.check(f[:n])
            if verdict is not TagVerdict.OK:
                if verdict is TagVerdict.BAD_TAG:
                    c.auth_bad += 1
                else:
                    c.auth_stale += 1
                return
            end -= AUTH_LEN
        msg = decode_payload(msg_id, f[3], bytes(f[4:end]))
        if msg is None:
            c.implausible += 1
            return
        c.frames_ok += 1
        self._out.append(msg)

    def _reject(self) -> None:
        """Skip the candidate's sync byte; re-scan the bytes after it, then the unread replay."""
        tail = self._frame[1 : self._n] + self._replay[self._ri : self._rn]
        self._replay[: len(tail)] = tail
        self._ri = 0
        self._rn = len(tail)
        self._n = 0
        self.counters.bytes_skipped += 1
        self.state = State.HUNT


def ground_decoder() -> V2Decoder:
    """The ground station's decoder: telemetry, acks, heartbeats."""
    return V2Decoder(GROUND_RECEIVES)


def vehicle_decoder(auth: Verifier | None = None) -> V2Decoder:
    """The vehicle's (firmware twin's) decoder: setpoints, commands, heartbeats; with ``auth``,
    authenticated frames only."""
    return V2Decoder(VEHICLE_RECEIVES, auth)


def decode_frame(frame: bytes) -> Message:
    """Strict decode of exactly one v2 frame; ProtocolError names what is wrong with it."""
    d = V2Decoder()
    msgs = d.feed(frame)
    c = d.counters
    if len(msgs) == 1 and c.frames_ok == 1 and c.bytes_skipped == 0 and d.pending == 0:
        return msgs[0]
    problems = [
        name
        for name in ("bad_crc", "bad_length", "oversize", "unknown_id", "implausible")
        if getattr(c, name)
    ]
    if c.bytes_skipped:
        problems.append(f"{c.bytes_skipped} bytes outside a frame")
    if d.pending:
        problems.append(f"{d.pending} bytes of an incomplete frame")
    if len(msgs) > 1:
        problems.append(f"{len(msgs)} frames")
    raise ProtocolError(
        f"not exactly one valid v2 frame ({', '.join(problems) or 'empty'}); "
        "frames start with 0xA5, see firmware/PROTOCOL.md"
    )
