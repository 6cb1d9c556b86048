"""Errors of `groundstation.runtime`: one root, `EmulatorError` (the only one the shell raises)."""

from __future__ import annotations


class EmulatorError(RuntimeError):
    """The emulator did not start; the message carries its output."""
