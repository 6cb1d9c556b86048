"""groundstation.station.errors."""

from __future__ import annotations


class StationError(ValueError):
    """A refused operator request; the message says what to change."""


class ValidationError(ValueError):
    """A refused set point; the message says what to change."""
