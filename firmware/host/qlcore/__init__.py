"""ctypes binding of the firmware core built as a host shared library (``make -C firmware host``).

Used by tests/test_firmware_*.py to drive the C core side by side with firmware_emu's twin.
`build()` runs the Makefile under a file lock (pytest-xdist workers may race) and returns the
library path; the wrappers mirror the twin's Python objects closely enough that a test can
feed both the same inputs. This module re-exports the pieces, which live by concept in:

- `qlcore.structs`: the ctypes mirrors of the C structs (`Counters`, `Params`, `Status`,
  `MAX_ROTORS`).
- `qlcore.lib`: building and loading the library (`make`, `build`, `Core`, `core`, `f32`,
  `FIRMWARE`, `LIB`).
- `qlcore.parser`: `CoreV2Decoder` / `CoreV1Decoder`: ``feed(bytes) -> list[Message]``, ``flush()``,
  ``counters`` (a groundstation ParserCounters), ``pending``; messages are rebuilt with the
  protocol package's own scaling from the integers the C decoder produced
  (`message_from_words`); `seal_frame`, `chaskey`, `siphash24`: the authenticated frames and
  MACs (core/auth.h, core/mac.h).
- `qlcore.control`: `Controller` (the AttitudeController's ``update`` / ``state`` /
  ``integrators_us``) and `Estimator` (raw MPU-6000 words in).
- `qlcore.firmware`: `CoreFirmware`, the board comms (``receive``, ``outgoing``, ``step``,
  ``status``) on a uint32 microsecond clock, and its `CalibrationState`.
"""

from __future__ import annotations

from qlcore.control import Controller, Estimator
from qlcore.firmware import CalibrationState, CoreFirmware
from qlcore.lib import FIRMWARE, LIB, Core, build, core, f32, make
from qlcore.parser import (
    CoreV1Decoder,
    CoreV2Decoder,
    _Decoder,
    chaskey,
    message_from_words,
    seal_frame,
    siphash24,
)
from qlcore.structs import MAX_ROTORS, Counters, Params, Status

__all__ = [
    "FIRMWARE",
    "LIB",
    "MAX_ROTORS",
    "CalibrationState",
    "Controller",
    "Core",
    "CoreFirmware",
    "CoreV1Decoder",
    "CoreV2Decoder",
    "Counters",
    "Estimator",
    "Params",
    "Status",
    "_Decoder",
    "build",
    "chaskey",
    "core",
    "f32",
    "make",
    "message_from_words",
    "seal_frame",
    "siphash24",
]
