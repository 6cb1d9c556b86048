"""The protocol fuzzers' message mixes, corruption classes and frame pools.

Shared by the volume fuzzing of the Python decoders
(tests/groundstation/protocol/test_protocol_corruption.py) and the C-against-Python parser
differential (tests/firmware/test_firmware_parser.py, through fwdiff.fuzz_streams).
"""

from __future__ import annotations

from collections.abc import Sequence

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
from groundstation.protocol.v2 import decode_payload, encode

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


def v2_frames(messages: Sequence[object]) -> tuple[list[bytes], list[object]]:
    frames = [encode(m) for m in messages]  # type: ignore[arg-type]
    return frames, [decode_payload(f[2], f[3], f[4:-2]) for f in frames]


def v1_frames(messages: Sequence[Setpoint]) -> tuple[list[bytes], list[object]]:
    frames = [v1.encode_setpoint(m) for m in messages]
    return frames, [v1.decode_setpoint(f) for f in frames]
