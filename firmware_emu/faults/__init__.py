"""Faults from the command line (`--fault`), one syntax for `firmware-emu serve`, `firmware-emu
sim` and `groundstation --emulate` (which passes them to serve): link loss, bit errors,
latency and jitter, outages (at a time or at random), mocap dropouts per body, emulator
restarts. The spec as data (`spec`), its parser (`parse`: the syntax is in its docstring),
its mapping onto the XBee link model (`link.faulted_link`) and what a lockstep run can take
(`lockstep.lockstep_faults`: per vehicle links and mocap dropouts). Pure. Errors: `FaultError`.
"""

from firmware_emu.faults.errors import FaultError, FaultSpecError
from firmware_emu.faults.link import faulted_link
from firmware_emu.faults.lockstep import LOCKSTEP_REFUSES, LockstepFaults, lockstep_faults
from firmware_emu.faults.parse import parse_fault, parse_faults
from firmware_emu.faults.spec import (
    KINDS,
    Fault,
    FaultPlan,
    RandomWindows,
    Window,
    WindowClock,
    random_windows,
)

__all__ = [
    "KINDS",
    "LOCKSTEP_REFUSES",
    "Fault",
    "FaultError",
    "FaultPlan",
    "FaultSpecError",
    "LockstepFaults",
    "RandomWindows",
    "Window",
    "WindowClock",
    "faulted_link",
    "lockstep_faults",
    "parse_fault",
    "parse_faults",
    "random_windows",
]
