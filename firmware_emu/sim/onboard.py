"""What flies a vehicle in the world: the `Onboard` seam, and the firmware twin behind it.

Per 200 Hz period `World.step` calls `ll_begin(t, dt, state, accel)` on every vehicle's onboard,
then `ll_end()` for its ESC pulses, so onboards may run between the two (the chips of two ELF
vehicles run on threads of their own, `firmware_emu.hil.ChipAutopilot`). `TwinOnboard` is the
IMU model and the autopilot twin with exactly the calls and order of before the seam existed;
`comms` gives the byte side (`VehicleComms`: `Firmware` for the twin) to the links.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.comms import Firmware, FirmwareConfig
from firmware_emu.autopilot.params import AutopilotParams
from firmware_emu.autopilot.types import AutopilotStatus
from firmware_emu.physics.imu import Imu, ImuSample
from groundstation.protocol.counters import ParserCounters


class VehicleComms(Protocol):
    """The byte side of a flight computer, as `LockstepLink` and the serve loop use it
    (`Firmware` for the twin)."""

    def receive(self, t: float, data: bytes) -> bytes:
        """Bytes from the radio at ``t`` (every tick, also none); returns immediate replies."""
        ...

    def outgoing(self, t: float) -> bytes:
        """What the vehicle transmits at ``t`` (telemetry, heartbeats, replies)."""
        ...

    @property
    def counters(self) -> ParserCounters: ...


class Onboard(Protocol):
    """What flies one vehicle: sensors in, ESC pulses out, bytes both ways, a status."""

    t_boot: float
    last_imu: ImuSample | None  # the last IMU sample in the twin's frame (logs)

    @property
    def calibration_delay_s(self) -> float:
        """How long after boot it calibrates (the runner's arming deadline counts from it)."""
        ...

    def ll_begin(self, t: float, dt: float, state: np.ndarray, accel: np.ndarray) -> None:
        """Start the LL period [t, t + dt): the truth ``state`` and the inertial acceleration
        ``accel`` [m/s²] at ``t``."""
        ...

    def ll_end(self) -> Sequence[float]:
        """The ESC pulses [µs] for the period begun last."""
        ...

    def status(self, t: float) -> AutopilotStatus: ...

    def comms(self, config: FirmwareConfig) -> VehicleComms:
        """Its byte side for a link of ``config`` (protocol, baud, reset cause)."""
        ...

    def close(self) -> None:
        """Release what it holds (a simulated chip, its thread); idempotent."""
        ...


class TwinOnboard:
    """The firmware twin: the IMU model's sample → `Autopilot.step`, at the period's start."""

    def __init__(self, imu: Imu, autopilot: Autopilot) -> None:
        self.imu = imu
        self.autopilot = autopilot
        self.t_boot = autopilot.t_boot
        self.last_imu: ImuSample | None = None
        self._pulses: Sequence[float] = ()

    @property
    def calibration_delay_s(self) -> float:
        return self.autopilot.params.calibration_delay_s

    def ll_begin(self, t: float, dt: float, state: np.ndarray, accel: np.ndarray) -> None:
        sample = self.imu.sample(t, state)
        self.last_imu = sample
        self._pulses = self.autopilot.step(t, sample)

    def ll_end(self) -> Sequence[float]:
        return self._pulses

    def status(self, t: float) -> AutopilotStatus:
        return self.autopilot.status(t)

    def comms(self, config: FirmwareConfig) -> Firmware:
        return Firmware(self.autopilot, config)

    def close(self) -> None:
        pass


# (name, its IMU model, its autopilot parameters, boot time) → what flies it
OnboardFactory = Callable[[str, Imu, AutopilotParams, float], Onboard]


def twin_onboard(name: str, imu: Imu, params: AutopilotParams, t_boot: float) -> TwinOnboard:
    return TwinOnboard(imu, Autopilot(params, t_boot=t_boot))
