"""Hostile uplink traffic for the authenticated-frame tests: forged frames and replays.

Each forged frame has a correct CRC, so that it reaches the tag check (a frame with a bad CRC
never gets that far: it is noise, counted bad_crc). Three kinds, in equal parts:

- ``random``: a genuine frame's header, payload and a fresh counter with a random tag;
- ``wrong_key``: a whole frame sealed with another key (e.g. a neighbour's vehicle's);
- ``bitflip``: a genuine frame with 1-8 bits flipped in bytes 1 … end-3 (length byte excepted,
  which would only re-frame it), CRC recomputed.
Replays are genuine frames sent again after they were accepted.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from groundstation.protocol.auth import TAG_LEN
from groundstation.protocol.crc import crc16

KINDS = ("random", "wrong_key", "bitflip")


def with_crc(body_and_crc: bytes | bytearray) -> bytes:
    """The frame with its CRC (the last two bytes) recomputed over bytes 1 … end-3."""
    f = bytearray(body_and_crc)
    f[-2:] = crc16(bytes(f[1:-2])).to_bytes(2, "little")
    return bytes(f)


def forged(
    real: Sequence[bytes], other: Sequence[bytes], rng: np.random.Generator
) -> tuple[list[bytes], list[str]]:
    """One forged frame per genuine frame of `real` (kinds in turn); `other[i]`: the same
    message sealed with another key (used for the wrong-key third)."""
    out, kinds = [], []
    for i, f in enumerate(real):
        kind = KINDS[i % 3]
        if kind == "random":
            g = bytearray(f)
            g[-2 - TAG_LEN : -2] = rng.bytes(TAG_LEN)
        elif kind == "wrong_key":
            g = bytearray(other[i])
        else:
            g = bytearray(f)
            for _ in range(int(rng.integers(1, 9))):
                pos = int(rng.integers(2, len(g) - 2))
                g[pos] ^= 1 << int(rng.integers(0, 8))
            if bytes(g) == f:  # flips that cancelled out: flip one more bit of the tag
                g[-3] ^= 0x01
        out.append(with_crc(g))
        kinds.append(kind)
    return out, kinds


__all__ = ["KINDS", "forged", "with_crc"]
