"""Errors of `firmware_emu.regression`: one root, `ReplayError`."""

from __future__ import annotations


class ReplayError(ValueError):
    """The log cannot be replayed (no firmware trace, bad override, ...)."""
