"""Chaskey, the radio link's MAC (Mouha et al., 2014; firmware/core/mac.cpp is its C twin).

A 128-bit key, a 128-bit state of four 32-bit words, one add-rotate-xor permutation per
16-byte block; the last block is xored with K1 = 2K (whole) or K2 = 4K (padded with 0x01 then
zeros) in GF(2^128). `ROUNDS` = 12 is Chaskey-12 (ISO/IEC 29192-6); 8 rounds is the original
Chaskey, whose reference test vectors the tests check (the rounds are the only difference).

Hand-written: PyPI's one Chaskey package (`chaskey` 0.0.4) is a young, pure-Python Chaskey-LTS
(16 rounds) with no track record, and the C firmware needs the exact same function anyway; the
tests pin this module to the reference vectors and to the C implementation byte for byte.
"""

from __future__ import annotations

import struct

KEY_LEN = 16
TAG_LEN = 16
ROUNDS = 12
_M = 0xFFFFFFFF
_W4 = struct.Struct("<4I")


def _times_two(k: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    c = 0x87 if k[3] >> 31 else 0
    return (
        ((k[0] << 1) ^ c) & _M,
        ((k[1] << 1) | (k[0] >> 31)) & _M,
        ((k[2] << 1) | (k[1] >> 31)) & _M,
        ((k[3] << 1) | (k[2] >> 31)) & _M,
    )


def _permute(v0: int, v1: int, v2: int, v3: int, rounds: int) -> tuple[int, int, int, int]:
    for _ in range(rounds):
        v0 = (v0 + v1) & _M
        v1 = ((v1 << 5) | (v1 >> 27)) & _M ^ v0
        v0 = ((v0 << 16) | (v0 >> 16)) & _M
        v2 = (v2 + v3) & _M
        v3 = ((v3 << 8) | (v3 >> 24)) & _M ^ v2
        v0 = (v0 + v3) & _M
        v3 = ((v3 << 13) | (v3 >> 19)) & _M ^ v0
        v2 = (v2 + v1) & _M
        v1 = ((v1 << 7) | (v1 >> 25)) & _M ^ v2
        v2 = ((v2 << 16) | (v2 >> 16)) & _M
    return v0, v1, v2, v3


class Chaskey:
    """A key and its subkeys; `tag(message)` is the 16-byte tag (truncate by slicing)."""

    __slots__ = ("_k", "_k1", "_k2", "rounds")

    def __init__(self, key: bytes, rounds: int = ROUNDS) -> None:
        if len(key) != KEY_LEN:
            raise ValueError(f"a Chaskey key is {KEY_LEN} bytes, got {len(key)}")
        k = _W4.unpack(key)
        self._k = k
        self._k1 = _times_two(k)
        self._k2 = _times_two(self._k1)
        self.rounds = rounds

    def __repr__(self) -> str:
        return f"Chaskey(rounds={self.rounds}, key=<hidden>)"

    def tag(self, message: bytes | bytearray | memoryview) -> bytes:
        m = bytes(message)
        v0, v1, v2, v3 = self._k
        r = self.rounds
        n = len(m)
        i = 0
        while n - i > 16:
            a, b, c, d = _W4.unpack_from(m, i)
            v0, v1, v2, v3 = _permute(v0 ^ a, v1 ^ b, v2 ^ c, v3 ^ d, r)
            i += 16
        rest = m[i:]
        if len(rest) == 16:
            last, ll = rest, self._k1
        else:
            last, ll = rest + b"\x01" + bytes(15 - len(rest)), self._k2
        a, b, c, d = _W4.unpack(last)
        v0, v1, v2, v3 = _permute(v0 ^ a ^ ll[0], v1 ^ b ^ ll[1], v2 ^ c ^ ll[2], v3 ^ d ^ ll[3], r)
        return _W4.pack(v0 ^ ll[0], v1 ^ ll[1], v2 ^ ll[2], v3 ^ ll[3])
