"""Volume fuzzing of the streaming decoders under seeded corruption (see firmware/PROTOCOL.md).

Stream: for each event, one corrupted frame, sometimes garbage, then one intact frame (sometimes
twice, sometimes swapped with the previous event's). A "false accept" is a decoded message equal
to none of the original (uncorrupted) messages. v2 must have none in >= 10^5 corrupted frames in
each direction and must decode every intact frame but in one case: a frame that lost only its
last byte, when that byte was 0xA5, completes with the next frame's sync byte (its CRC then
holds: it is decoded correctly) and the next frame, robbed of its sync, is lost. v1's
false-accept rate is measured and must match the documented value.

Run ``python tests/test_protocol_corruption.py`` to print the per-class table for PROTOCOL.md.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from groundstation.protocol import v1
from groundstation.protocol.messages import (
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Heartbeat,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import ground_decoder, vehicle_decoder
from groundstation.protocol.v2 import MAX_FRAME, SYNC, decode_payload, encode

CLASSES = (
    "bitflip1",  # one bit
    "bitflip2-3",  # two or three bits anywhere
    "bitflip4-8",  # four to eight bits anywhere (beyond CRC-16's guaranteed distance)
    "byte",  # one byte replaced by another value
    "burst2",  # two adjacent bytes replaced
    "truncate",  # frame cut short, the rest never sent
    "delete",  # one byte lost
    "insert",  # one random byte inserted
    "stutter",  # one byte received twice
    "splice",  # head of this frame + tail of another frame of the same type
    "interleave",  # bytes of this frame riffled with another frame's
)
N_FRAMES = 100_000  # corrupted frames per direction per run (the 10^5)
V1_N_FRAMES = 40_000
POOL = 20_000  # distinct messages the events draw from
V1_FALSE_ACCEPT_RATE = 0.170  # measured, written in firmware/PROTOCOL.md
V1_RATE_TOLERANCE = 0.02


# ----------------------------------------------------------------------------- message makers
def setpoints(rng: np.random.Generator, n: int, tilt_deg: float = 30.0) -> list[Setpoint]:
    r = rng.uniform(-1, 1, (n, 4)) * np.radians([tilt_deg, tilt_deg, 180, 180])
    thrust = rng.uniform(1000, 2000, n)
    seq = rng.integers(0, 256, n)
    return [
        Setpoint(float(a), float(b), float(c), float(t), float(d), int(s))
        for (a, b, c, d), t, s in zip(r, thrust, seq, strict=True)
    ]


def uplink_messages(rng: np.random.Generator, n: int) -> list[object]:
    """Ground → vehicle mix: 90 % setpoints, 5 % commands, 5 % heartbeats."""
    out: list[object] = list(setpoints(rng, n))
    kinds = list(CommandKind)
    for i in np.flatnonzero(rng.random(n) < 0.1):
        s = int(rng.integers(0, 256))
        if rng.random() < 0.5:
            out[i] = Command(kinds[int(rng.integers(0, len(kinds)))], s)
        else:
            out[i] = Heartbeat(float(rng.uniform(0, 4e6)), 2, s)
    return out


def telemetries(rng: np.random.Generator, n: int) -> list[Telemetry]:
    f = rng.uniform(-1, 1, (n, 6)) * np.radians([180, 90, 180, 2000, 2000, 2000])
    pulses = rng.uniform(1000, 2000, (n, 4))
    t = rng.uniform(0, 4e6, n)
    ints = rng.integers(0, 2**16, (n, 5))
    out = []
    for i in range(n):
        has = bool(ints[i, 4] & 1)
        out.append(
            Telemetry(
                t=float(t[i]),
                mode=VehicleMode(int(ints[i, 0] % 3)),
                led_on=bool(ints[i, 0] & 8),
                calibration_remaining_s=float(ints[i, 1] % 4100) / 100,
                armed=bool(ints[i, 0] & 16),
                failsafe=Failsafe(int(ints[i, 1] % 3)),
                attitude=(float(f[i, 0]), float(f[i, 1]), float(f[i, 2])),
                rates=(float(f[i, 3]), float(f[i, 4]), float(f[i, 5])),
                pulses_us=(
                    float(pulses[i, 0]),
                    float(pulses[i, 1]),
                    float(pulses[i, 2]),
                    float(pulses[i, 3]),
                ),
                loop_rate_hz=float(ints[i, 2] % 3000) / 10,
                frames_good=int(ints[i, 2]),
                frames_bad=int(ints[i, 3]),
                bytes_skipped=int(ints[i, 4]),
                last_seq=int(ints[i, 3] % 256) if has else None,
                last_seq_t=float(t[i]) - float(ints[i, 1] % 3000) / 1000 if has else None,
                seq=int(ints[i, 0] % 256),
            )
        )
    return out


def downlink_messages(rng: np.random.Generator, n: int) -> list[object]:
    """Vehicle → ground mix: 80 % telemetry, 10 % acks, 10 % heartbeats."""
    out: list[object] = list(telemetries(rng, n))
    kinds, reasons = list(CommandKind), list(AckReason)
    for i in np.flatnonzero(rng.random(n) < 0.2):
        s = int(rng.integers(0, 256))
        if rng.random() < 0.5:
            k = kinds[int(rng.integers(0, len(kinds)))]
            code = reasons[int(rng.integers(0, len(reasons)))]
            out[i] = CommandAck(k, s, bool(rng.random() < 0.5), reason_code=code)
        else:
            out[i] = Heartbeat(float(rng.uniform(0, 4e6)), 2, s)
    return out


# ----------------------------------------------------------------------------- corruption
def corrupt(cls: int, a: bytes, b: bytes, rng: np.random.Generator) -> bytes:
    """Frame ``a`` damaged by corruption class ``cls`` (``b``: another frame of the same type)."""
    n = len(a)
    name = CLASSES[cls]
    if name.startswith("bitflip"):
        k = {"bitflip1": 1, "bitflip2-3": int(rng.integers(2, 4)), "bitflip4-8": 0}[name]
        k = k or int(rng.integers(4, 9))
        arr = np.frombuffer(a, np.uint8).copy()
        bits = rng.choice(8 * n, size=k, replace=False)
        np.bitwise_xor.at(arr, bits // 8, (1 << (bits % 8)).astype(np.uint8))
        return arr.tobytes()
    if name == "byte":
        i = int(rng.integers(0, n))
        return a[:i] + bytes([(a[i] + int(rng.integers(1, 256))) % 256]) + a[i + 1 :]
    if name == "burst2":
        i = int(rng.integers(0, n - 1))
        new = rng.integers(0, 256, 2, dtype=np.uint8).tobytes()
        while new == a[i : i + 2]:
            new = rng.integers(0, 256, 2, dtype=np.uint8).tobytes()
        return a[:i] + new + a[i + 2 :]
    if name == "truncate":
        return a[: int(rng.integers(1, n))]
    if name == "delete":
        i = int(rng.integers(0, n))
        return a[:i] + a[i + 1 :]
    if name == "insert":
        i = int(rng.integers(1, n))
        return a[:i] + bytes([int(rng.integers(0, 256))]) + a[i:]
    if name == "stutter":
        i = int(rng.integers(0, n))
        return a[: i + 1] + a[i:]
    if name == "splice":
        m = min(n, len(b))
        i = int(rng.integers(1, m))
        return a[:i] + b[i:]
    # interleave: a random riffle of the two frames' bytes, each keeping its own order
    order = rng.permutation(np.r_[np.zeros(n, bool), np.ones(len(b), bool)])
    ia, ib = iter(a), iter(b)
    return bytes(next(ib) if o else next(ia) for o in order)


@dataclass
class Result:
    corrupted: int = 0
    false_accepts: int = 0
    intact: int = 0
    intact_decoded: int = 0
    intact_missed: int = 0  # intact frames not decoded by the next idle gap
    borrow_risk: int = 0  # corrupted frames that lost only their last byte, which was 0xA5
    per_class: Counter[str] = field(default_factory=Counter)
    per_class_false: Counter[str] = field(default_factory=Counter)
    counters: object = None
    max_pending: int = 0

    @property
    def false_accept_rate(self) -> float:
        return self.false_accepts / self.corrupted


def run(
    frames: Sequence[bytes],
    originals: Sequence[object],
    decoder: object,
    seed: int,
    n: int,
) -> Result:
    """Feed ``n`` events built from the pool ``frames`` to ``decoder``; tally the result.

    Each event draws two pool frames: the first is corrupted (the second serves as the other
    frame of splices and riffles), the second follows intact. ``originals[j]`` is the decoded
    form of frame j.
    Half the events end with an idle gap (``flush``); after one, no intact frame may still be
    waiting. Between gaps an intact frame may be decoded late (behind a truncated frame) but
    never lost or reordered.
    """
    rng = np.random.default_rng(seed)
    feed: Callable[[bytes], Sequence[object]] = decoder.feed  # type: ignore[attr-defined]
    flush: Callable[[], Sequence[object]] = decoder.flush  # type: ignore[attr-defined]
    known = set(originals)
    res = Result()
    pairs = rng.integers(0, len(frames), (n, 2))
    classes = rng.integers(0, len(CLASSES), n)
    garbage_len = np.where(rng.random(n) < 0.2, rng.integers(1, 24, n), 0)
    dup = rng.random(n) < 0.05
    swap = rng.random(n) < 0.05
    idle = rng.random(n) < 0.5
    held: tuple[bytes, object] | None = None
    expected: list[object] = []  # intact messages sent, in order, not yet matched
    for i in range(n):
        cls = int(classes[i])
        ia, ib = int(pairs[i, 0]), int(pairs[i, 1])
        bad = corrupt(cls, frames[ia], frames[ib], rng)
        good, good_msg = frames[ib], originals[ib]
        chunk = bad + rng.integers(0, 256, int(garbage_len[i]), dtype=np.uint8).tobytes()
        if swap[i] and held is None:  # send this intact frame after the next one
            held = (good, good_msg)
        else:
            chunk += good
            expected.append(good_msg)
            if dup[i]:
                chunk += good
                expected.append(good_msg)
            if held is not None:
                chunk += held[0]
                expected.append(held[1])
                held = None
        cut = int(rng.integers(0, len(chunk) + 1))  # two chunks of random size
        got = list(feed(chunk[:cut])) + list(feed(chunk[cut:]))
        res.max_pending = max(res.max_pending, decoder.pending)  # type: ignore[attr-defined]
        if idle[i]:
            got += flush()
        name = CLASSES[cls]
        res.borrow_risk += bad == frames[ia][:-1] and frames[ia][-1] == SYNC
        res.corrupted += 1
        res.per_class[name] += 1
        wrong = sum(1 for m in got if m not in known)
        res.false_accepts += wrong
        res.per_class_false[name] += wrong
        # match decoded messages against the intact ones in order (extra ones are the
        # corrupted frame's own original surviving, e.g. when a spliced tail equals its own)
        for m in got:
            if m in expected:
                k = expected.index(m)
                res.intact_missed += k  # skipped over: lost
                res.intact_decoded += 1
                del expected[: k + 1]
        if idle[i]:
            res.intact_missed += len(expected)
            expected.clear()
    res.intact = res.intact_decoded + res.intact_missed + len(expected)
    res.counters = decoder.counters  # type: ignore[attr-defined]
    return res


def v2_frames(messages: Sequence[object]) -> tuple[list[bytes], list[object]]:
    frames = [encode(m) for m in messages]  # type: ignore[arg-type]
    return frames, [decode_payload(f[2], f[3], f[4:-2]) for f in frames]


def v1_frames(messages: Sequence[Setpoint]) -> tuple[list[bytes], list[object]]:
    frames = [v1.encode_setpoint(m) for m in messages]
    return frames, [v1.decode_setpoint(f) for f in frames]


def measure(case: str) -> Result:
    """One seeded volume run: "v2 uplink", "v2 downlink" or "v1"."""
    if case == "v2 uplink":
        frames, orig = v2_frames(uplink_messages(np.random.default_rng(11), POOL))
        return run(frames, orig, vehicle_decoder(), seed=12, n=N_FRAMES)
    if case == "v2 downlink":
        frames, orig = v2_frames(downlink_messages(np.random.default_rng(21), POOL))
        return run(frames, orig, ground_decoder(), seed=22, n=N_FRAMES)
    if case == "v1":
        frames, orig = v1_frames(setpoints(np.random.default_rng(31), POOL, 20.0))
        return run(frames, orig, v1.V1Decoder(), seed=32, n=V1_N_FRAMES)
    raise ValueError(case)


# ----------------------------------------------------------------------------- tests
def test_v2_uplink_accepts_no_corrupted_frame_in_1e5() -> None:
    res = measure("v2 uplink")
    assert res.corrupted >= 100_000
    assert res.false_accepts == 0, res.per_class_false
    assert res.intact_missed <= res.borrow_risk <= 2e-4 * res.corrupted  # see docstring
    assert res.max_pending <= MAX_FRAME


def test_v2_downlink_accepts_no_corrupted_frame_in_1e5() -> None:
    res = measure("v2 downlink")
    assert res.corrupted >= 100_000
    assert res.false_accepts == 0, res.per_class_false
    assert res.intact_missed <= res.borrow_risk <= 2e-4 * res.corrupted
    assert res.max_pending <= MAX_FRAME


def test_v1_false_accept_rate_is_real_and_as_documented() -> None:
    res = measure("v1")
    rate = res.false_accept_rate
    assert rate > 0.0  # the ambiguity is real: no checksum, in-range corruption passes
    assert math.isclose(rate, V1_FALSE_ACCEPT_RATE, abs_tol=V1_RATE_TOLERANCE), rate
    assert res.max_pending <= v1.FRAME_LEN


if __name__ == "__main__":
    import time

    for case in ("v2 uplink", "v2 downlink", "v1"):
        t0 = time.perf_counter()
        r = measure(case)
        print(
            f"{case}: {r.corrupted} corrupted, {r.false_accepts} false accepts "
            f"({r.false_accept_rate:.4f}), intact {r.intact_decoded}/{r.intact}, missed "
            f"{r.intact_missed} (borrow risk {r.borrow_risk}), {time.perf_counter() - t0:.1f} s"
        )
        for c in CLASSES:
            print(
                f"  {c:11s} {r.per_class_false[c] / r.per_class[c]:.4f}  ({r.per_class_false[c]})"
            )
        print(" ", r.counters)
