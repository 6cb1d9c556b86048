"""Errors of `firmware_emu.coupling`: one root, `CouplingError`."""

from __future__ import annotations


class CouplingError(ValueError):
    """Two vehicles cannot be coupled as asked; the message says what to change."""


class AeroError(CouplingError):
    """An aerodynamic model was asked for something outside its validity."""
