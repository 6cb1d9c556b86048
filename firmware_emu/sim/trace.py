"""firmware_emu.sim.trace."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from firmware_emu.autopilot.comms import Firmware
from firmware_emu.physics.imu import ImuSample


# -- recording payloads (used by servelog and record_lockstep) --------------------------------
def config_payload(cfg: Any) -> dict[str, Any]:
    """A `FirmwareConfig` as logged: never its radio key (a key must not reach a log), only
    whether it had one (``authenticated``)."""
    d = dataclasses.asdict(cfg)
    key = d.pop("radio_key", None)
    d["authenticated"] = key is not None
    return d


def setup_payload(name: str, fw: Firmware) -> dict[str, Any]:
    return {
        "vehicle": name,
        "t_boot": fw.autopilot.t_boot,
        "firmware": config_payload(fw.config),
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
        "pulses_us": [*map(float, pulses)],
    }
