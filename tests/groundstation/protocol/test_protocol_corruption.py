"""Volume fuzzing of the streaming decoders under seeded corruption (see firmware/PROTOCOL.md).

Stream: for each event, one corrupted frame, sometimes garbage, then one intact frame (sometimes
twice, sometimes swapped with the previous event's). A "false accept" is a decoded message equal
to none of the original (uncorrupted) messages. v2 must have none in >= 10^5 corrupted frames in
each direction and must decode every intact frame but in one case: a frame that lost only its
last byte, when that byte was 0xA5, completes with the next frame's sync byte (its CRC then
holds: it is decoded correctly) and the next frame, robbed of its sync, is lost. v1's
false-accept rate is measured and must match the documented value.

Run ``python -m tests.groundstation.protocol.test_protocol_corruption`` (from the repository
root) to print the per-class table for PROTOCOL.md. The message makers and the corruption
classes are in tests/support/corruption.py (the C parser differential uses them too).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pytest

from groundstation.protocol import v1
from groundstation.protocol.parser import ground_decoder, vehicle_decoder
from groundstation.protocol.v2 import MAX_FRAME, SYNC
from tests.support.corruption import (
    CLASSES,
    corrupt,
    downlink_messages,
    setpoints,
    uplink_messages,
    v1_frames,
    v2_frames,
)

pytestmark = pytest.mark.slow  # 10^5 corrupted frames per direction (~20 s)

N_FRAMES = 100_000  # corrupted frames per direction per run (the 10^5)
V1_N_FRAMES = 40_000
POOL = 20_000  # distinct messages the events draw from
V1_FALSE_ACCEPT_RATE = 0.170  # measured, written in firmware/PROTOCOL.md
V1_RATE_TOLERANCE = 0.02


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
