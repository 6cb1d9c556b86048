"""`firmware-emu`: the vehicle side from the command line (`main`)."""

from firmware_emu.cli.main import main
from firmware_emu.cli.sim import read_run

__all__ = ["main", "read_run"]
