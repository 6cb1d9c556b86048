"""Errors of `firmware_emu.sim`: one root, `SimError`."""

from __future__ import annotations


class SimError(ValueError):
    """Root error of the lockstep runner and its outputs."""


class SimSetupError(SimError):
    """A run's gains or parameters are refused; the message says what is valid."""


class CompareError(SimError):
    """A log that cannot be compared; the message says which and why."""
