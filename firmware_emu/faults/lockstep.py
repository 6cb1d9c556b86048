"""The `--fault`s a lockstep run (`firmware-emu sim`) can take: each vehicle's `LinkSetup`
(link faults, a `:VEHICLE` one for that vehicle only) and which bodies motion capture misses
when (`SimConfig.links`, `SimConfig.mocap_hidden`). It has no emulator process to restart:
restarts are refused, saying where they work. Pure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from firmware_emu.faults.link import faulted_link
from firmware_emu.faults.parse import parse_faults
from firmware_emu.faults.spec import FaultPlan, WindowClock
from firmware_emu.link.setup import LinkSetup

LOCKSTEP_REFUSES = {
    "restart": "restart: a lockstep sim has no emulator process to restart; restarts are for "
    "`firmware-emu serve` and `groundstation --emulate`",
}
HORIZON_S = 3600.0  # random windows are drawn this far (a lockstep run is minutes)


@dataclass(frozen=True)
class LockstepFaults:
    """A sim run's faults: per vehicle its link, and its motion-capture dropouts."""

    plan: FaultPlan
    links: dict[str, LinkSetup]
    dropouts: dict[str, WindowClock]

    def mocap_hidden(self, name: str, t: float) -> bool:
        """Whether motion capture misses ``name`` at ``t`` [s] (the run's clock)."""
        clock = self.dropouts.get(name)
        return clock is not None and clock.active(t)


def lockstep_faults(
    setup: LinkSetup, texts: Sequence[str], vehicles: Sequence[str], seed: int
) -> LockstepFaults:
    """The faults ``texts`` on a scenario whose vehicles share ``setup``; FaultSpecError."""
    plan = parse_faults(texts, vehicles, seed=seed, refuse=LOCKSTEP_REFUSES)
    links = {
        v: replace(setup, params=faulted_link(setup.link_params(), plan, v, HORIZON_S))
        for v in vehicles
    }
    dropouts = {
        v: WindowClock(plan.windows("mocap-dropout", v, HORIZON_S))
        for v in vehicles
        if plan.of("mocap-dropout", v)
    }
    return LockstepFaults(plan, links, dropouts)
