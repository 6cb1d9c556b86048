"""`firmware-emu replay`: a recorded run re-injected into the twin as a bit-exact regression test.
Errors: `ReplayError`.
"""

from firmware_emu.regression.errors import ReplayError
from firmware_emu.regression.rerun import parse_overrides, record_lockstep, replay_log, report_lines

__all__ = ["ReplayError", "parse_overrides", "record_lockstep", "replay_log", "report_lines"]
