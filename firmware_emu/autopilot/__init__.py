"""The firmware twin, module for module with `firmware/core/`: `Autopilot` (autopilot.cpp: modes,
arming, failsafe), `Calibration` (calibration.cpp), `AttitudeController` (control.cpp), the
parameters (params.h) and `Firmware` (comms.cpp: parser → autopilot → acks, telemetry,
heartbeat). Pure: time and inputs are arguments. Errors: `AutopilotError`.
"""

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.autopilot.control import AttitudeController
from firmware_emu.autopilot.errors import AutopilotError
from firmware_emu.autopilot.params import AutopilotParams, autopilot_params_for
from firmware_emu.autopilot.types import (
    AutopilotMode,
    FailsafeStage,
    MessageDecoder,
    MessageEncoder,
)

__all__ = [
    "AttitudeController",
    "Autopilot",
    "AutopilotError",
    "AutopilotMode",
    "AutopilotParams",
    "FailsafeStage",
    "Firmware",
    "FirmwareConfig",
    "MessageDecoder",
    "MessageEncoder",
    "autopilot_params_for",
]
