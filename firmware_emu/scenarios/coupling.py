"""The thesis's coupling scenarios (3.3, figs 3.9–3.11) and their pass criteria.

* ``static-coupling`` (fig 3.9, "air rescue"): the lower vehicle hovers; the upper flies beside
  it, then docks on it from above; the joint controller holds, then lands the stack: the lower
  ends on the ground, the upper stays a linkage offset above it.
* ``intercept`` (fig 3.10): the target flies at a set velocity; the chaser, launched from the
  ground 1 s later, intercepts it (3.25) and docks; the stack flies to a new set point.
* ``intercept-maneuver`` (fig 3.11): as ``intercept``, but the target turns 90° mid-pursuit,
  which sends the chaser's gain schedule back to its low launch gains.

Calibration: these scenarios use a 5 s autopilot calibration (`CALIBRATION_S`) instead of the
thesis's 40 s so that 50-seed sweeps stay short; the IMU bias then is still settling (up to
≈ 1.5° left to drift), which the ground station's integral trim absorbs (`control.trim`).
Metrics and criteria are in `coupling_metrics.py`.
"""

from __future__ import annotations

from dataclasses import replace

from firmware_emu.scenarios.base import CouplingSpec, ScenarioSpec, VehicleSetup, Waypoint
from firmware_emu.scenarios.coupling_metrics import evaluate_coupling
from groundstation.scenarios.catalogue import (
    INTERCEPT_SCHEDULE,
    JOINT_SCHEDULE,
    AfterCoupling,
)

CALIBRATION_S = 5.0  # [s] see the module docstring
UPPER, LOWER = "chaser", "target"
TARGET_SPEED_M_S = 0.4  # target's set velocity [m/s] (thesis fig 3.10 scale)
TURN_T = 7.0  # flight time of the target's 90° turn in intercept-maneuver [s]
# The gain schedules are the ground station's (`groundstation.scenarios.catalogue`), shared
# with the live scenarios.


def _coupling(start_t: float, after: tuple[AfterCoupling, ...]) -> CouplingSpec:
    return CouplingSpec(
        upper=UPPER,
        lower=LOWER,
        start_t=start_t,
        schedule=INTERCEPT_SCHEDULE,
        joint_schedule=JOINT_SCHEDULE,
        after=after,
    )


def static_coupling() -> ScenarioSpec:
    return ScenarioSpec(
        name="static-coupling",
        description="upper docks on a hovering lower vehicle, the stack lands it (air rescue)",
        vehicles=(
            VehicleSetup(UPPER, start=(-1.0, 0.0, 0.0)),
            VehicleSetup(LOWER, start=(0.0, 0.0, 0.0)),
        ),
        waypoints=(
            Waypoint(0.0, LOWER, (0.0, 0.0, 1.0)),
            Waypoint(0.0, UPPER, (-1.0, 0.0, 1.95)),
        ),
        flight_s=22.0,
        evaluate=evaluate_coupling,
        calibration_s=CALIBRATION_S,
        figure="3.9",
        coupling=_coupling(4.0, (AfterCoupling(3.0, "land"),)),
    )


def _target_legs(turn: bool, v: float) -> tuple[Waypoint, ...]:
    legs = [
        Waypoint(0.0, LOWER, (0.0, 0.0, 1.0)),
        Waypoint(3.0, LOWER, (0.0, 0.0, 1.0), 0.0, (v, 0, 0)),
    ]
    if turn:
        legs.append(Waypoint(TURN_T, LOWER, ((TURN_T - 3.0) * v, 0.0, 1.0), 0.0, (0.0, v, 0.0)))
    return tuple(legs)


def intercept(turn: bool = False, speed_m_s: float = TARGET_SPEED_M_S) -> ScenarioSpec:
    """The target's speed is a parameter for sweeps (`benchmarks/coupling_sweep.py`)."""
    name = "intercept-maneuver" if turn else "intercept"
    what = "turns 90° mid-pursuit" if turn else "flies straight"
    return ScenarioSpec(
        name=name,
        description=f"chaser launched 1 s after the target ({speed_m_s} m/s, {what}) "
        "captures it; the stack flies to a new set point",
        vehicles=(
            VehicleSetup(UPPER, start=(-1.0, 0.5, 0.0)),
            VehicleSetup(LOWER, start=(0.0, 0.0, 0.0)),
        ),
        waypoints=_target_legs(turn, speed_m_s),
        flight_s=27.0,
        evaluate=evaluate_coupling,
        calibration_s=CALIBRATION_S,
        figure="3.11" if turn else "3.10",
        coupling=_coupling(4.0, (AfterCoupling(2.0, "goto", (0.0, 0.0, 0.5)),)),
    )


def intercept_maneuver() -> ScenarioSpec:
    return intercept(turn=True)


def with_coupling(spec: ScenarioSpec, **changes: object) -> ScenarioSpec:
    """``spec`` with fields of its `CouplingSpec` replaced (sweeps, tests)."""
    assert spec.coupling is not None
    return replace(spec, coupling=replace(spec.coupling, **changes))  # type: ignore[arg-type]
