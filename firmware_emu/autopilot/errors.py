"""firmware_emu.autopilot.errors."""

from __future__ import annotations


class AutopilotError(Exception):
    """Misuse of the autopilot core (e.g. `Autopilot.feed` without a decoder)."""
