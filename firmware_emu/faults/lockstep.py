"""The `--fault`s a lockstep run (`firmware-emu sim`) can take, as its scenario's `LinkSetup`.

The runner gives every vehicle the scenario's one link, so link faults apply to all vehicles
(a `:VEHICLE` is refused when there are several), and it has no emulator process to restart
and no motion-capture hook: those kinds are refused, saying where they work. Pure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from firmware_emu.faults.errors import FaultSpecError
from firmware_emu.faults.link import faulted_link
from firmware_emu.faults.parse import parse_faults
from firmware_emu.faults.spec import FaultPlan
from firmware_emu.link.setup import LinkSetup

LOCKSTEP_REFUSES = {
    "restart": "restart: a lockstep sim has no emulator process to restart; restarts are for "
    "`firmware-emu serve` and `groundstation --emulate`",
    "mocap-dropout": "mocap-dropout: the lockstep runner has no motion-capture hook yet; use "
    "`firmware-emu serve` or `groundstation --emulate`",
}
HORIZON_S = 3600.0  # random outages are drawn this far (a lockstep run is minutes)


def lockstep_link(
    setup: LinkSetup, texts: Sequence[str], vehicles: Sequence[str], seed: int
) -> tuple[LinkSetup, FaultPlan]:
    """`setup` with the faults, and the plan (for the log's metadata); FaultSpecError."""
    plan = parse_faults(texts, vehicles, seed=seed, refuse=LOCKSTEP_REFUSES)
    for f in plan.faults:
        if f.target is not None and len(vehicles) > 1:
            raise FaultSpecError(f.text, f.text.rindex(":") + 1, "a lockstep sim gives every "
                                 "vehicle the same link: drop the :VEHICLE")  # fmt: skip
    params = faulted_link(setup.link_params(), plan, vehicles[0], HORIZON_S)
    return replace(setup, params=params), plan
