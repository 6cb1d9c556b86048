"""firmware_emu.coupling.errors."""

from __future__ import annotations


class AeroError(ValueError):
    """An aerodynamic model was asked for something outside its validity."""


class CouplingError(ValueError):
    """Two vehicles cannot be coupled as asked; the message says what to change."""
