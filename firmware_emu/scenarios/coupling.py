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

What a run reports (flight time τ, SI): capture time and time from the chaser's launch, miss
distance, relative and closing speed and relative tilt at capture (from the envelope's judgement at
contact), failed contacts before it, delay until the ground station saw the coupling, peak
tilt per vehicle, and how long any controller output sat at a limit: the ground station's
(roll/pitch at the 20° wire limit or thrust at its bounds, per HL tick) and the autopilots'
(any motor pulse at the ESC's floor or ceiling while airborne, per log sample).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from firmware_emu.physics.dynamics import PHI, THETA
from firmware_emu.scenarios.base import (
    CouplingSpec,
    Recording,
    ScenarioSpec,
    VehicleSetup,
    Waypoint,
)
from firmware_emu.scenarios.metrics import Criterion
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


# -- what a coupling scenario measures ------------------------------------------------------
MAX_CAPTURE_S = {"static-coupling": 16.0}  # capture by this flight time [s]; default below
DEFAULT_MAX_CAPTURE_S = 22.0
PEAK_TILT_DEG = 25.0
FINAL_ERROR_M = 0.10  # stack within this of its last set point over the final second [m]
PULSE_FLOOR_US, PULSE_CEIL_US = 1100.0, 2000.0  # ESC range (autopilot defaults)


def _sat_time(rec: Recording, name: str, hl_rate_hz: float) -> tuple[float, float]:
    """(ground-station saturation time, motor saturation time) in flight [s].

    Flight ends when the station reports a landing (a landed stack idles on its autopilots'
    attitude loops with motors at the floor pulse, which is not saturation).
    """
    a = rec.vehicles[name].arrays()
    landed = [t - rec.t_flight_start for t, e in rec.events if "landed" in e]
    t_end = min(landed) if landed else math.inf
    hl = a["hl_saturated"][(a["hl_t"] >= 0.0) & (a["hl_t"] < t_end)]
    keep = a["t"] < t_end
    t, st, pulses = a["t"][keep], a["state"][keep], a["pulses_us"][keep]
    if not len(t):
        return float(np.sum(hl)) / hl_rate_hz, 0.0
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    # airborne, armed and not idling (idle sends every motor the floor pulse)
    idle = np.all(pulses <= PULSE_FLOOR_US + 0.5, axis=1)
    flying = (st[:, 2] > 0.1) & np.all(pulses > PULSE_FLOOR_US - 50.0, axis=1) & ~idle
    at_limit = np.any((pulses <= PULSE_FLOOR_US + 0.5) | (pulses >= PULSE_CEIL_US - 0.5), axis=1)
    return float(np.sum(hl)) / hl_rate_hz, float(np.sum(flying & at_limit)) * dt


def evaluate_coupling(
    rec: Recording, spec: ScenarioSpec
) -> tuple[list[Criterion], dict[str, float]]:
    cs = spec.coupling
    assert cs is not None
    t0 = rec.t_flight_start
    m: dict[str, float] = {}
    ok = [c for c in rec.captures if c.result.success]
    failed = [c for c in rec.captures if not c.result.success and (not ok or c.t < ok[0].t)]
    m["failed_attempts"] = float(len(failed))
    m["captured"] = 1.0 if ok else 0.0
    t_cap = ok[0].t - t0 if ok else math.nan
    m["capture_time_s"] = t_cap
    m["capture_after_launch_s"] = t_cap - cs.start_t
    r = ok[0].result if ok else (failed[-1].result if failed else None)
    m["miss_at_capture_mm"] = math.nan if r is None else 1e3 * r.miss_m
    m["rel_speed_at_capture_m_s"] = math.nan if r is None else r.relative_speed_m_s
    m["closing_speed_at_capture_m_s"] = math.nan if r is None else r.closing_speed_m_s
    m["rel_tilt_at_capture_deg"] = math.nan if r is None else math.degrees(r.tilt_rad)
    m["detection_delay_s"] = rec.coupling_detected_t - t0 - t_cap
    peak = 0.0
    for name in rec.vehicles:
        a = rec.vehicles[name].arrays()
        st = a["state"]
        tilt = float(np.degrees(np.max(np.abs(st[:, [PHI, THETA]])))) if len(st) else math.nan
        m[f"{name}.peak_tilt_deg"] = tilt
        peak = max(peak, tilt)
        hl_s, motor_s = _sat_time(rec, name, spec.hl_rate_hz)
        m[f"{name}.hl_saturated_s"] = hl_s
        m[f"{name}.motor_saturated_s"] = motor_s
    m["peak_tilt_deg"] = peak
    m["saturated_s"] = max(
        max(m[f"{n}.hl_saturated_s"], m[f"{n}.motor_saturated_s"]) for n in rec.vehicles
    )
    up, lo = rec.vehicles[cs.upper].arrays(), rec.vehicles[cs.lower].arrays()
    before = (lo["t"] < (t_cap if ok else math.inf)) & (lo["t"] > 3.0)  # after take-off
    m[f"{cs.lower}.min_z_before_capture_m"] = (
        float(np.min(lo["state"][before, 2])) if np.any(before) else math.nan
    )
    crit = [
        Criterion("captured", m["captured"], 1.0, ">="),
        Criterion(
            "capture_time_s",
            t_cap if ok else math.inf,
            MAX_CAPTURE_S.get(spec.name, DEFAULT_MAX_CAPTURE_S),
        ),
        Criterion("peak_tilt_deg", peak, PEAK_TILT_DEG),
    ]
    last = up["t"] >= up["t"][-1] - 1.0
    if any(a.action == "land" for a in cs.after):
        after = up["t"] >= (t_cap if ok else math.inf)
        m[f"{cs.upper}.min_z_after_capture_m"] = (
            float(np.min(up["state"][after, 2])) if np.any(after) else math.nan
        )
        m[f"{cs.lower}.final_z_m"] = float(np.mean(lo["state"][last, 2]))
        off = cs.intercept.linkage_offset_m
        crit += [
            Criterion(f"{cs.lower}.final_z_m", m[f"{cs.lower}.final_z_m"], 0.03),
            Criterion(
                f"{cs.upper}.min_z_after_capture_m",
                m[f"{cs.upper}.min_z_after_capture_m"],
                off - 0.02,
                ">=",
            ),
        ]
    else:
        err = np.linalg.norm(up["state"][last, :3] - up["pos_sp"][last], axis=1)
        m["final_error_m"] = float(np.mean(err))
        crit.append(Criterion("final_error_m", m["final_error_m"], FINAL_ERROR_M))
    return crit, m
