"""Errors of `firmware_emu.autopilot`: one root, `AutopilotError`."""

from __future__ import annotations


class AutopilotError(Exception):
    """Misuse of the autopilot core (e.g. `Autopilot.feed` without a decoder)."""
