"""Errors of `groundstation.station`: one root, `StationError`."""

from __future__ import annotations


class StationError(ValueError):
    """A refused operator request; the message says what to change."""


class ValidationError(StationError):
    """A refused set point; the message says what to change."""
