"""Errors of `groundstation.mavlink`: one root, `MavlinkError`."""

from __future__ import annotations


class MavlinkError(ValueError):
    """A bad MAVLink URL or bridge configuration; the message says what is expected."""
