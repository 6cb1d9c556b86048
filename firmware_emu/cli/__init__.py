"""`firmware-emu`: the vehicle side from the command line.

The console script and `python -m firmware_emu` run `firmware_emu.cli.main.main`; `sim` holds
`sim` and `compare`, `replay` the bit-exact regression, `choices` the names the parser offers.
"""

from firmware_emu.cli.sim import read_run

__all__ = ["read_run"]
