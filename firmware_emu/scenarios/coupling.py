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

from firmware_emu.scenarios.base import (
    AfterCoupling,
    CouplingSpec,
    ScenarioSpec,
    VehicleSetup,
    Waypoint,
)
from firmware_emu.scenarios.coupling_metrics import evaluate_coupling
from groundstation.control.pd import PDGains
from groundstation.control.schedule import Advance, GainSchedule, Stage

CALIBRATION_S = 5.0  # [s] see the module docstring
UPPER, LOWER = "chaser", "target"
TARGET_SPEED_M_S = 0.4  # target's set velocity [m/s] (thesis fig 3.10 scale)
TURN_T = 7.0  # flight time of the target's 90° turn in intercept-maneuver [s]

# Interception gains (3.3.3). Launch: ωn ≈ 1 rad/s, ζ ≈ 1, so a 1–2 m initial error stays
# under the 20° tilt limit; pursuit: the foundation's tuned gains (ωn 1.4, ζ 0.6–0.85); docking:
# ωn ≈ 2 rad/s, ζ ≈ 0.8 for the 15 mm capture envelope. Raised after 3 s of low gains
# ("launch" then "reacquire") and after the error stayed < 0.15 m for 1 s; a target manoeuvre
# restarts at "reacquire" (1.5 s of low gains). Docking trim: Ki = 3 < Kp Kd = 12.8.
LAUNCH = PDGains(kp=(1.0, 1.0, 1.5), kd=(2.0, 2.0, 2.4))
PURSUIT = PDGains(kp=(2.0, 2.0, 2.0), kd=(1.7, 1.7, 2.4))
DOCK = PDGains(kp=(4.0, 4.0, 3.0), kd=(3.2, 3.2, 3.2))
INTERCEPT_SCHEDULE = GainSchedule(
    "intercept",
    (
        Stage("launch", LAUNCH, Advance(after_s=1.5)),
        Stage("reacquire", LAUNCH, Advance(after_s=1.5)),
        Stage("pursuit", PURSUIT, Advance(after_s=2.0, error_below_m=0.15, hold_s=1.0)),
        Stage("dock", DOCK, trim_ki=(3.0, 3.0, 1.5)),
    ),
    restart_on=(("target_maneuver", "reacquire"),),
)
# Joint controller (stack, m_T = 1.14 kg): moderate right after coupling, critically damped in z
# (kd = 2 sqrt(kp)); raised after 3 s once the error stayed < 0.1 m for 1 s.
JOINT_MODERATE = PDGains(kp=(1.0, 1.0, 1.0), kd=(1.5, 1.5, 2.0))
JOINT_AGGRESSIVE = PDGains(kp=(2.0, 2.0, 2.25), kd=(2.2, 2.2, 3.0))
JOINT_SCHEDULE = GainSchedule(
    "joint",
    (
        Stage("moderate", JOINT_MODERATE, Advance(after_s=3.0, error_below_m=0.1, hold_s=1.0)),
        Stage("aggressive", JOINT_AGGRESSIVE),
    ),
)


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
