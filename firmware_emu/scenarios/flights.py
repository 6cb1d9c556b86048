"""The foundation's closed-loop scenarios (thesis §4.3 experiments) and their pass criteria."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from firmware_emu.link.setup import LinkSetup
from firmware_emu.physics.dynamics import PHI, THETA
from firmware_emu.scenarios.base import (
    Expectation,
    Outcome,
    Push,
    Recording,
    ScenarioSpec,
    VehicleSetup,
    Waypoint,
)
from firmware_emu.scenarios.metrics import Criterion, fraction_true, recovery_time, step_metrics

HOVER_Z = 1.0  # [m]
BAND_M = 0.05  # settling band [m]


def _flight(rec: Recording, name: str) -> dict[str, np.ndarray]:
    return rec.vehicles[name].arrays()


def _common(rec: Recording, name: str, t_from: float = 0.0) -> dict[str, float]:
    a = _flight(rec, name)
    sel = a["t"] >= t_from
    st = a["state"][sel]
    tilt = np.degrees(np.max(np.abs(st[:, [PHI, THETA]]))) if st.size else math.nan
    vr = rec.vehicles[name]
    hl_sel = a["hl_t"] >= 0.0
    return {
        f"{name}.peak_tilt_deg": float(tilt),
        f"{name}.ground_contact_steps": float(vr.contact_steps_in_flight),
        f"{name}.hl_saturated_frac": fraction_true(a["hl_saturated"][hl_sel]),
    }


def _hover_errors(rec: Recording, name: str, t_from: float) -> dict[str, float]:
    a = _flight(rec, name)
    sel = a["t"] >= t_from
    err = np.linalg.norm(a["state"][sel, :3] - a["pos_sp"][sel], axis=1)
    return {
        f"{name}.max_error_m": float(np.max(err)) if err.size else math.nan,
        f"{name}.rms_error_m": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
    }


# -- hover -------------------------------------------------------------------------------
def _eval_hover(rec: Recording, spec: ScenarioSpec) -> tuple[list[Criterion], dict[str, float]]:
    m = _common(rec, "quad1") | _hover_errors(rec, "quad1", 8.0)
    crit = [
        Criterion("quad1.max_error_m", m["quad1.max_error_m"], 0.10),
        Criterion("quad1.rms_error_m", m["quad1.rms_error_m"], 0.04),
        Criterion("quad1.peak_tilt_deg", _common(rec, "quad1", 8.0)["quad1.peak_tilt_deg"], 5.0),
        Criterion("quad1.ground_contact_steps", m["quad1.ground_contact_steps"], 0.0),
    ]
    return crit, m


def hover(link: LinkSetup | None = None, name: str = "hover") -> ScenarioSpec:
    return ScenarioSpec(
        name=name,
        description="take off to 1 m and hold for 20 s",
        vehicles=(VehicleSetup("quad1"),),
        waypoints=(Waypoint(0.0, "quad1", (0.0, 0.0, HOVER_Z)),),
        flight_s=28.0,
        evaluate=_eval_hover,
        link=link or LinkSetup(),
        figure="",
    )


def broadcast_latency() -> ScenarioSpec:
    """The hover with XBee broadcast mode's ~1 s variable latency (thesis §4.2.1)."""
    spec = hover(LinkSetup("v2", "broadcast"), name="broadcast-latency")
    return replace(
        spec,
        description="hover with ~1 s variable command latency (XBee broadcast): diverges",
        expect=Expectation(
            Outcome.DIVERGES,
            diverged_if=("quad1.max_error_m", "quad1.peak_tilt_deg"),
            why="the thesis (§4.2.1) found broadcast mode's latency destabilising",
        ),
    )


# -- point to point (fig 4.8) ------------------------------------------------------------
P2P_LEGS = (
    (0.0, (0.0, 0.0, HOVER_Z)),
    (8.0, (1.0, 0.0, HOVER_Z)),
    (16.0, (1.0, 1.0, 1.5)),
    (24.0, (0.0, 0.0, HOVER_Z)),
)
P2P_END = 32.0


def _step_criteria(
    rec: Recording,
    name: str,
    legs: tuple[tuple[float, tuple[float, float, float]], ...],
    end: float,
) -> tuple[list[Criterion], dict[str, float]]:
    a = _flight(rec, name)
    t, pos = a["t"], a["state"][:, :3]
    metrics: dict[str, float] = {}
    worst_over = 0.0
    worst_settle = 0.0
    worst_ss = 0.0
    for i in range(1, len(legs)):
        t0, p1 = legs[i]
        p0 = legs[i - 1][1]
        t1 = legs[i + 1][0] if i + 1 < len(legs) else end
        for ax, axis in enumerate("xyz"):
            step = p1[ax] - p0[ax]
            if abs(step) < 1e-9:
                continue
            sm = step_metrics(t, pos[:, ax], t0, t1, p0[ax], p1[ax], BAND_M)
            key = f"{name}.leg{i}.{axis}"
            metrics[f"{key}.overshoot_pct"] = 100 * sm.overshoot_frac
            metrics[f"{key}.settling_s"] = sm.settling_time_s
            metrics[f"{key}.steady_error_m"] = sm.steady_error_m
            metrics[f"{key}.rise_s"] = sm.rise_time_s
            worst_over = max(worst_over, sm.overshoot_frac)
            worst_settle = max(worst_settle, sm.settling_time_s)
            worst_ss = max(worst_ss, sm.steady_error_m)
    metrics[f"{name}.max_overshoot_pct"] = 100 * worst_over
    metrics[f"{name}.max_settling_s"] = worst_settle
    metrics[f"{name}.max_steady_error_m"] = worst_ss
    metrics |= _common(rec, name)
    crit = [
        Criterion(f"{name}.max_overshoot_pct", metrics[f"{name}.max_overshoot_pct"], 25.0),
        Criterion(f"{name}.max_settling_s", worst_settle, 6.0),
        Criterion(f"{name}.max_steady_error_m", worst_ss, 0.03),
        Criterion(f"{name}.peak_tilt_deg", metrics[f"{name}.peak_tilt_deg"], 21.0),
        Criterion(f"{name}.ground_contact_steps", metrics[f"{name}.ground_contact_steps"], 0.0),
    ]
    return crit, metrics


def _eval_p2p(rec: Recording, spec: ScenarioSpec) -> tuple[list[Criterion], dict[str, float]]:
    return _step_criteria(rec, "quad1", P2P_LEGS, P2P_END)


def point_to_point() -> ScenarioSpec:
    return ScenarioSpec(
        name="point-to-point",
        description="single vehicle flies a sequence of set points (thesis fig 4.8)",
        vehicles=(VehicleSetup("quad1"),),
        waypoints=tuple(Waypoint(t, "quad1", p) for t, p in P2P_LEGS),
        flight_s=P2P_END,
        evaluate=_eval_p2p,
        figure="4.8",
    )


# -- push (fig 4.9) ----------------------------------------------------------------------
PUSH_T = 10.0
PUSH_FORCE_N = (3.0, 1.0, 0.0)  # 0.1 s → Δv ≈ 0.6 m/s on a 520 g vehicle


def _eval_push(rec: Recording, spec: ScenarioSpec) -> tuple[list[Criterion], dict[str, float]]:
    a = _flight(rec, "quad1")
    t = a["t"]
    dev = np.linalg.norm(a["state"][:, :3] - a["pos_sp"], axis=1)
    after = t >= PUSH_T
    m = _common(rec, "quad1")
    m["quad1.push_max_deviation_m"] = float(np.max(dev[after]))
    m["quad1.push_recovery_s"] = recovery_time(t, dev, PUSH_T, BAND_M)
    m |= _hover_errors(rec, "quad1", 8.0)
    crit = [
        Criterion("quad1.push_recovery_s", m["quad1.push_recovery_s"], 5.0),
        Criterion("quad1.push_max_deviation_m", m["quad1.push_max_deviation_m"], 0.6),
        Criterion("quad1.ground_contact_steps", m["quad1.ground_contact_steps"], 0.0),
    ]
    return crit, m


def push() -> ScenarioSpec:
    return ScenarioSpec(
        name="push",
        description="hover, then a 0.1 s push of (3, 1, 0) N at t = 10 s (thesis fig 4.9)",
        vehicles=(VehicleSetup("quad1"),),
        waypoints=(Waypoint(0.0, "quad1", (0.0, 0.0, HOVER_Z)),),
        pushes=(Push(PUSH_T, "quad1", PUSH_FORCE_N, 0.1),),
        flight_s=20.0,
        evaluate=_eval_push,
        figure="4.9",
    )


# -- two vehicles (fig 4.10) -------------------------------------------------------------
TWO_LEGS = {
    "quad1": ((0.0, (0.0, 0.0, HOVER_Z)), (8.0, (1.0, 0.0, HOVER_Z)), (16.0, (1.0, -1.0, 1.2))),
    "quad2": ((0.0, (0.0, 1.5, HOVER_Z)), (8.0, (1.0, 1.5, 1.3)), (16.0, (0.0, 1.5, HOVER_Z))),
}
TWO_END = 24.0


def _eval_two(rec: Recording, spec: ScenarioSpec) -> tuple[list[Criterion], dict[str, float]]:
    crit: list[Criterion] = []
    m: dict[str, float] = {}
    for name, legs in TWO_LEGS.items():
        c, mm = _step_criteria(rec, name, legs, TWO_END)
        crit += c
        m |= mm
    p1 = _flight(rec, "quad1")["state"][:, :3]
    p2 = _flight(rec, "quad2")["state"][:, :3]
    n = min(len(p1), len(p2))
    sep = float(np.min(np.linalg.norm(p1[:n] - p2[:n], axis=1)))
    m["min_separation_m"] = sep
    crit.append(Criterion("min_separation_m", sep, 0.8, ">="))
    return crit, m


def two_vehicles() -> ScenarioSpec:
    return ScenarioSpec(
        name="two-vehicles",
        description="two vehicles fly point to point side by side (thesis fig 4.10)",
        vehicles=(
            VehicleSetup("quad1", start=(0.0, 0.0, 0.0)),
            VehicleSetup("quad2", start=(0.0, 1.5, 0.0)),
        ),
        waypoints=tuple(Waypoint(t, name, p) for name, legs in TWO_LEGS.items() for t, p in legs),
        flight_s=TWO_END,
        evaluate=_eval_two,
        figure="4.10",
    )
