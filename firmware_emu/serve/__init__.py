"""`firmware-emu serve`: the world in real time behind one virtual serial port per vehicle, motion
capture over UDP, and its log.
"""

from firmware_emu.serve.log import FLUSH_DEFER_MAX_S, FLUSH_SLACK_S, ServeLog
from firmware_emu.serve.loopstats import LoopStats, loop_report
from firmware_emu.serve.options import (
    DEFAULT_LINK_DIR,
    DEFAULT_MOCAP_PORT,
    ServeOptions,
    check_options,
)
from firmware_emu.serve.server import serve

__all__ = [
    "DEFAULT_LINK_DIR",
    "DEFAULT_MOCAP_PORT",
    "FLUSH_DEFER_MAX_S",
    "FLUSH_SLACK_S",
    "LoopStats",
    "ServeLog",
    "ServeOptions",
    "check_options",
    "loop_report",
    "serve",
]
