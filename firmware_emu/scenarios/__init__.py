"""Named, parameterised scenarios for the lockstep runner."""

from __future__ import annotations

from collections.abc import Callable

from firmware_emu.scenarios.base import Expectation, Outcome, ScenarioResult, ScenarioSpec
from firmware_emu.scenarios.coupling import intercept, intercept_maneuver, static_coupling
from firmware_emu.scenarios.flights import (
    broadcast_latency,
    hover,
    point_to_point,
    push,
    two_vehicles,
)

# Closed-loop scenarios; `luukkonen2011` is open loop and runs through `openloop.py`.
SCENARIOS: dict[str, Callable[[], ScenarioSpec]] = {
    "hover": hover,
    "point-to-point": point_to_point,
    "push": push,
    "two-vehicles": two_vehicles,
    "broadcast-latency": broadcast_latency,
    "static-coupling": static_coupling,
    "intercept": intercept,
    "intercept-maneuver": intercept_maneuver,
}
OPEN_LOOP = ("luukkonen2011",)


def scenario_names() -> list[str]:
    return [*OPEN_LOOP, *SCENARIOS]


def get_scenario(name: str) -> ScenarioSpec:
    try:
        return SCENARIOS[name]()
    except KeyError:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(scenario_names())}") from None


__all__ = [
    "SCENARIOS",
    "Expectation",
    "Outcome",
    "ScenarioResult",
    "ScenarioSpec",
    "get_scenario",
    "scenario_names",
]
