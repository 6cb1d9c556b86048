"""Errors of `firmware_emu.hil`: one root, `HilError`."""

from __future__ import annotations


class HilError(ValueError):
    """Root error of the board emulator: the message says what was refused and why."""


class FirmwareImageError(HilError):
    """An ELF the emulated board refuses: missing, not an ELF, not AVR, another MCU."""


class HarnessBuildError(HilError):
    """libqlhil.so could not be built or loaded (the message has make's output)."""
