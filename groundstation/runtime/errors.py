"""groundstation.runtime.errors."""

from __future__ import annotations


class EmulatorError(RuntimeError):
    """The emulator did not start; the message carries its output."""
