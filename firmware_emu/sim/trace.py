"""firmware_emu.sim.trace."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from firmware_emu.autopilot.comms import Firmware
from firmware_emu.physics.imu import ImuSample


# -- recording payloads (used by servelog and record_lockstep) --------------------------------
def setup_payload(name: str, fw: Firmware) -> dict[str, Any]:
    return {
        "vehicle": name,
        "t_boot": fw.autopilot.t_boot,
        "firmware": dataclasses.asdict(fw.config),
        "autopilot": dataclasses.asdict(fw.autopilot.params),
    }


def trace_payload(
    t: float, rx: bytes, reply: bytes, imu: ImuSample | None, pulses: Sequence[float]
) -> dict[str, Any]:
    s = imu
    return {
        "t": t,
        "rx": rx.hex(),
        "reply": reply.hex(),
        "imu": [] if s is None else [s.t, s.roll, s.pitch, s.yaw, s.p, s.q, s.r],
        "pulses_us": [float(p) for p in pulses],
    }
