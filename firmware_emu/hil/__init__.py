"""The real firmware in the loop: the APM 2.6 ELF on simavr with the board emulated around it.

`Chip` (chip.py) runs one ELF on libsimavr's ATmega2560 through the C harness
firmware/hil/ (``make -C firmware hil``, built on demand): MPU-6000 on SPI, ESC pulse
widths, the radio UART, LEDs, watchdog resets. `BoardMap` / `APM26` (board.py) is the board's
pin and register map from the datasheets and the APM 2.6 schematic, independent of the
firmware's own header. Errors: `HilError` (errors.py).
"""

from __future__ import annotations

from firmware_emu.hil.board import APM26, BoardMap, EscOutput, McuMap, Pin
from firmware_emu.hil.chip import Chip
from firmware_emu.hil.elf import check_elf
from firmware_emu.hil.errors import FirmwareImageError, HarnessBuildError, HilError

__all__ = [
    "APM26",
    "BoardMap",
    "Chip",
    "EscOutput",
    "FirmwareImageError",
    "HarnessBuildError",
    "HilError",
    "McuMap",
    "Pin",
    "check_elf",
]
