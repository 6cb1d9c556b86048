"""Errors of `groundstation.mocap`: one root, `MocapError`."""

from __future__ import annotations


class MocapError(ValueError):
    """A bad motion-capture URL or configuration; the message says what is expected."""
