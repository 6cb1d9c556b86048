"""firmware_emu.sim.errors."""

from __future__ import annotations


class CompareError(ValueError):
    """A log that cannot be compared; the message says which and why."""


class SimSetupError(ValueError):
    """A run's gains or parameters are refused; the message says what is valid."""
