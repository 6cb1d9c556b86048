"""`firmware-emu serve --check`: the options and faults checked, nothing started.

What `groundstation --emulate` runs before it starts the emulator (it never imports
firmware_emu): exit 2 and the refusal on stderr, or exit 0 and the faults as serve prints them
("fault quad1: outage 30+3 s"), which the ground station shows in its TUI. A --firmware ELF's
image is checked too (that it is an AVR ELF the chip can run).
"""

from __future__ import annotations

import sys

from firmware_emu.serve.faulting import ServeFaults
from firmware_emu.serve.options import ServeOptions, check_options, fault_plan, vehicle_names


def check_serve(opts: ServeOptions) -> int:
    refused = check_options(opts)
    if not refused and opts.firmware is not None:
        from firmware_emu.hil.elf import check_elf
        from firmware_emu.hil.errors import HilError

        try:
            check_elf(opts.firmware)  # the image only (serve also builds the harness)
        except HilError as e:
            refused = str(e)
    if refused:
        print(f"firmware-emu serve: {refused}", file=sys.stderr)
        return 2
    for line in ServeFaults(fault_plan(opts), vehicle_names(opts), opts.duration_s).lines():
        print(line)
    print("ok")
    return 0
