"""firmware_emu.regression.errors."""

from __future__ import annotations


class ReplayError(ValueError):
    """The log cannot be replayed (no firmware trace, bad override, ...)."""
