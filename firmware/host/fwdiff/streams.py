"""Parser streams for the differential: bytes in chunks with idle gaps.

`fuzz_streams` builds them with the protocol fuzzers' own corruptions and the event layout of
the `run` in tests/groundstation/protocol/test_protocol_corruption.py (rewritten here);
`noise_streams` is sync-rich byte soup with intact and truncated frames mixed in. Both cut the
bytes into random chunks (`_chunked`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class Stream:
    """Bytes in chunks; ``idle[i]``: the link goes idle (flush) after chunk i."""

    chunks: list[bytes]
    idle: list[bool]

    def with_flipped_byte(self, chunk: int, index: int, mask: int = 0x01) -> Stream:
        c = bytearray(self.chunks[chunk])
        c[index] ^= mask
        chunks = list(self.chunks)
        chunks[chunk] = bytes(c)
        return Stream(chunks, list(self.idle))


def _chunked(data: bytes, rng: np.random.Generator, max_chunks: int = 4) -> list[bytes]:
    k = int(rng.integers(1, max_chunks + 1))
    if k == 1 or len(data) < 2:
        return [data]
    cuts = sorted(int(c) for c in rng.integers(0, len(data) + 1, k - 1))
    edges = [0, *cuts, len(data)]
    return [data[a:b] for a, b in itertools.pairwise(edges)]


def fuzz_streams(
    frames: Sequence[bytes],
    corrupt: Callable[[int, bytes, bytes, np.random.Generator], bytes],
    n_classes: int,
    seed: int,
) -> Iterator[Stream]:
    """One stream per event of the protocol fuzzer: a corrupted frame, sometimes garbage, then
    the intact frame (sometimes twice, sometimes held back and sent after the next event's);
    randomly chunked; the link goes idle after the event half of the time."""
    rng = np.random.default_rng(seed)
    n = len(frames) // 2
    classes = rng.integers(0, n_classes, n)
    garbage_len = np.where(rng.random(n) < 0.2, rng.integers(1, 24, n), 0)
    dup = rng.random(n) < 0.05
    swap = rng.random(n) < 0.05
    idle = rng.random(n) < 0.5
    held: bytes | None = None
    for i in range(n):
        bad = corrupt(int(classes[i]), frames[2 * i], frames[2 * i + 1], rng)
        good = frames[2 * i + 1]
        data = bad + rng.integers(0, 256, int(garbage_len[i]), dtype=np.uint8).tobytes()
        if swap[i] and held is None:
            held = good
        else:
            data += good + (good if dup[i] else b"")
            if held is not None:
                data += held
                held = None
        chunks = _chunked(data, rng)
        flags = [False] * len(chunks)
        flags[-1] = bool(idle[i])
        yield Stream(chunks, flags)


def noise_streams(frames: Sequence[bytes], n: int, seed: int) -> Iterator[Stream]:
    """Byte soup rich in sync bytes and plausible lengths/ids, with intact frames mixed in:
    exercises the HUNT/LEN/ID paths and the replay of nested candidates."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        parts = []
        for _ in range(int(rng.integers(1, 5))):
            r = rng.random()
            if r < 0.4:
                parts.append(frames[int(rng.integers(0, len(frames)))])
            elif r < 0.7:
                f = frames[int(rng.integers(0, len(frames)))]
                parts.append(f[: int(rng.integers(1, len(f)))])  # truncated
            else:
                b = rng.integers(0, 256, int(rng.integers(1, 30)), dtype=np.uint8)
                b[rng.random(b.size) < 0.3] = 0xA5
                parts.append(b.tobytes())
        data = b"".join(parts)
        chunks = _chunked(data, rng, 6)
        flags = [bool(rng.random() < 0.3) for _ in chunks]
        yield Stream(chunks, flags)
