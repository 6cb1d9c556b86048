"""Errors of `groundstation.keys`: one root, `KeyFileError`."""

from __future__ import annotations


class KeyFileError(ValueError):
    """A key file that cannot be used as it is (missing, unreadable, readable by others,
    malformed); the message says which file and what to run or change."""
