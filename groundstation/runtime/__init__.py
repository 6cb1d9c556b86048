"""The real-time shell of the ground station: the high-level loop in its own process.

`RuntimeProcess` (what a UI holds) runs `Runtime` (clock, serial links, motion capture, log file,
UI pipe) around `StationCore`, the loop's pure decisions (operator requests, downlink bytes,
snapshots). `Link` reopens serial ports behind pyserial URLs; `Emulator` starts `firmware-emu
serve` on ptys; `LoopTrace` and the stats measure the loop. Errors: `EmulatorError`.
"""

from groundstation.runtime.core import StationCore
from groundstation.runtime.emulator import Emulator, EmulatorOptions, free_udp_port
from groundstation.runtime.errors import EmulatorError
from groundstation.runtime.links import CONNECTED, CONNECTING, LOST, Link, stale_symlink
from groundstation.runtime.loop import EMULATOR_RT_PRIORITY, LoopTrace, apply_scheduling
from groundstation.runtime.process import RuntimeProcess
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.shell import Runtime, RuntimeOptions
from groundstation.runtime.stats import LatencyTracker, PeriodStats, RateMeter, downlink_floor_s
from groundstation.runtime.vehicle import VehiclePort

__all__ = [
    "CONNECTED",
    "CONNECTING",
    "EMULATOR_RT_PRIORITY",
    "LOST",
    "Emulator",
    "EmulatorError",
    "EmulatorOptions",
    "LatencyTracker",
    "Link",
    "LoopTrace",
    "PeriodStats",
    "RateMeter",
    "Runtime",
    "RuntimeOptions",
    "RuntimeProcess",
    "RuntimeSettings",
    "StationCore",
    "VehiclePort",
    "apply_scheduling",
    "downlink_floor_s",
    "free_udp_port",
    "stale_symlink",
]
