"""A secret key held so that it does not leak by accident: `Secret`.

Its `repr`, `str` and format show a fingerprint, never the bytes; the bytes are reached only
through `reveal()` (greppable: every use is a place where the key leaves this object). The
fingerprint (the first 8 bytes of SHA-256 over a fixed label and the key, in hex) identifies a
key in logs and on screen without telling anything about it.

MAVProxy's `signing setup PASSPHRASE` / `signing key PASSPHRASE` turn an ASCII passphrase into
the 32-byte MAVLink 2 signing key as SHA-256(passphrase); `Secret.from_passphrase` does the same,
so an operator types the key file's passphrase into MAVProxy and both ends hold one key.
`subkey(purpose)` derives independent keys for other uses (HMAC-SHA256 keyed with the key over
`quadlink/<purpose>`), so the radio's MAC key (issue 16) and the MAVLink signing key can come
from one key file without one use weakening the other.
"""

from __future__ import annotations

import hashlib
import hmac

from groundstation.keys.errors import KeyFileError

KEY_BYTES = 32
PASSPHRASE_CHARS = frozenset(
    "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_.~+=/@%"
)
MIN_PASSPHRASE = 16


class Secret:
    """32 secret bytes (see the module docstring). Compared in constant time; hashable by
    fingerprint; picklable (it crosses to the runtime's process)."""

    __slots__ = ("_key",)

    def __init__(self, key: bytes) -> None:
        if not isinstance(key, bytes | bytearray) or len(key) != KEY_BYTES:
            raise KeyFileError(f"a key is {KEY_BYTES} bytes")
        self._key = bytes(key)

    @classmethod
    def from_passphrase(cls, passphrase: str) -> Secret:
        """The key MAVProxy makes of `passphrase` (SHA-256 of its ASCII bytes)."""
        check_passphrase(passphrase)
        return cls(hashlib.sha256(passphrase.encode("ascii")).digest())

    def reveal(self) -> bytes:
        """The key's bytes. Every caller is a place where the key leaves this object."""
        return self._key

    @property
    def fingerprint(self) -> str:
        """16 hex digits that name the key (safe to log and show)."""
        return hashlib.sha256(b"quadlink-key-fingerprint\0" + self._key).hexdigest()[:16]

    def subkey(self, purpose: str, size: int = 16) -> bytes:
        """A key for `purpose` derived from this one: HMAC-SHA256(key, "quadlink/" + purpose),
        truncated to `size` bytes (e.g. `subkey("radio")`, 16 bytes for a 128-bit MAC)."""
        if not (1 <= size <= KEY_BYTES):
            raise ValueError(f"a subkey is 1 to {KEY_BYTES} bytes")
        d = hmac.new(self._key, b"quadlink/" + purpose.encode(), hashlib.sha256).digest()
        return d[:size]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Secret) and hmac.compare_digest(self._key, other._key)

    def __hash__(self) -> int:
        return hash(self.fingerprint)

    def __repr__(self) -> str:
        return f"Secret(fingerprint={self.fingerprint})"

    __str__ = __repr__

    def __format__(self, spec: str) -> str:
        return repr(self)

    def __reduce__(self) -> tuple[type[Secret], tuple[bytes]]:
        return (Secret, (self._key,))


def check_passphrase(passphrase: str) -> str:
    """`passphrase` if MAVProxy can take it as one argument (ASCII, no spaces) and it is long
    enough; KeyFileError saying what is wrong otherwise."""
    bad = sorted(set(passphrase) - PASSPHRASE_CHARS)
    if bad:
        raise KeyFileError(
            "a passphrase is letters, digits and -_.~+=/@% only (MAVProxy takes it as one "
            f"ASCII word); this one has {len(bad)} other character(s)"
        )
    if len(passphrase) < MIN_PASSPHRASE:
        raise KeyFileError(f"a passphrase has at least {MIN_PASSPHRASE} characters")
    return passphrase
