"""MAVLink 2 signing, checked on what clients send: pure (time is an argument).

A signed MAVLink 2 frame ends in 13 bytes: a link id, a 48-bit timestamp (10 µs units since
2015-01-01 UTC) and the first 6 bytes of SHA-256(key ‖ frame up to the signature ‖ link id ‖
timestamp). `SigningPolicy.check(frame, stamp)` accepts a frame when (in this order):

1. it is signed (else "unsigned"; unless `allow_unsigned`, then it passes as unsigned);
2. its signature matches the key (compared in constant time; else "bad signature");
3. its timestamp is later than the last accepted one of its stream (link id, system,
   component), else "replayed"; a stream not heard yet must not be older than `window_s`
   before `stamp`, the station's clock in the same units, else "stale" (a recording);

and only then moves the stream's timestamp on. Why not pymavlink's own check (its parser with
`setup_signing`): it moves the stream's timestamp *before* it checks the signature, so one
forged frame with a timestamp in the future makes every genuine frame after it "old" (a
denial of service for anyone who can send a datagram); it compares signatures with `!=`; and
it says only "Invalid signature", where the operator needs to know unsigned from replayed.
The signing of what the bridge sends is pymavlink's (`MAVLink.signing`), set up by the link.
"""

from __future__ import annotations

import hashlib
import hmac
from collections import Counter
from dataclasses import dataclass

from groundstation.keys import Secret

EPOCH_2015 = 1420070400  # 2015-01-01T00:00:00Z [s]
STAMP_HZ = 100_000  # timestamp units per second (10 µs)
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
MAX_STREAMS = 256  # streams remembered; beyond, the oldest are forgotten (new ones: window)


def signing_stamp(unix_s: float) -> int:
    """The MAVLink signing timestamp of a wall-clock time [s since 1970]."""
    return int((max(unix_s, EPOCH_2015) - EPOCH_2015) * STAMP_HZ)


@dataclass(frozen=True)
class Verdict:
    """What `SigningPolicy.check` decided: `ok`, and `reason` ("signed", "unsigned allowed",
    "unsigned", "bad signature", "replayed", "stale", "not MAVLink 2")."""

    ok: bool
    reason: str


class SigningPolicy:
    """Owns the key, the newest accepted timestamp of each stream and the counts of each
    verdict's reason (`counts`)."""

    def __init__(self, key: Secret, *, allow_unsigned: bool = False, window_s: float = 60.0):
        self._key = key
        self.allow_unsigned = allow_unsigned
        self.window = int(window_s * STAMP_HZ)
        self.streams: dict[tuple[int, int, int], int] = {}
        self.counts: Counter[str] = Counter()

    @property
    def fingerprint(self) -> str:
        return self._key.fingerprint

    def check(self, frame: bytes, stamp: int) -> Verdict:
        """The verdict on one received frame (see the module docstring)."""
        v = self._check(frame, stamp)
        self.counts[v.reason] += 1
        return v

    def refused(self) -> int:
        """How many frames were refused so far."""
        return sum(n for r, n in self.counts.items() if r not in ("signed", "unsigned allowed"))

    def _check(self, frame: bytes, stamp: int) -> Verdict:
        if len(frame) < 12 or frame[0] != 0xFD:
            if self.allow_unsigned:
                return Verdict(True, "unsigned allowed")
            return Verdict(False, "not MAVLink 2")
        if not frame[2] & IFLAG_SIGNED or len(frame) < 12 + SIGNATURE_LEN:
            if self.allow_unsigned:
                return Verdict(True, "unsigned allowed")
            return Verdict(False, "unsigned")
        signed, sig = frame[:-6], frame[-6:]
        want = hashlib.sha256(self._key.reveal() + signed).digest()[:6]
        if not hmac.compare_digest(want, sig):
            return Verdict(False, "bad signature")
        link_id = frame[-13]
        ts = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, frame[5], frame[6])
        last = self.streams.get(stream)
        if last is not None and ts <= last:
            return Verdict(False, "replayed")
        if last is None and ts + self.window < stamp:
            return Verdict(False, "stale")
        if last is None and len(self.streams) >= MAX_STREAMS:
            del self.streams[min(self.streams, key=self.streams.__getitem__)]
        self.streams[stream] = ts
        return Verdict(True, "signed")
