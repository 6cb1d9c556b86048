"""`firmware-emu sim` and `firmware-emu compare`: the lockstep runs and their comparison.

The shells of `cli.main`'s two research commands: `options` parses and checks a run's command
line (gains, rates, `--fw` overrides, `--fault`s, `--firmware`: refused before anything runs),
`run` runs the scenario and writes its MCAP/CSV/PNG, `compare` reads the runs' result records
back and prints `firmware_emu.sim.compare`'s table.
"""

from firmware_emu.cli.sim.compare import cmd_compare, read_run
from firmware_emu.cli.sim.options import gain_list
from firmware_emu.cli.sim.run import cmd_sim

__all__ = ["cmd_compare", "cmd_sim", "gain_list", "read_run"]
