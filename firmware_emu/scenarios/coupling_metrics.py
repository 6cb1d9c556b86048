"""What a coupling scenario measures, and when it counts as a success.

Reported (flight time τ, SI): capture time and time from the chaser's launch, miss distance,
relative and closing speed and relative tilt at capture (from the envelope's judgement at
contact), failed contacts before it, delay until the ground station saw the coupling, peak
tilt per vehicle, and how long any controller output sat at a limit: the ground station's
(roll/pitch at the 20° wire limit or thrust at its bounds, per HL tick) and the autopilots'
(any motor pulse at the ESC's floor or ceiling while airborne, per log sample).
"""

from __future__ import annotations

import math

import numpy as np

from firmware_emu.physics.dynamics import PHI, THETA
from firmware_emu.scenarios.base import Recording, ScenarioSpec
from firmware_emu.scenarios.metrics import Criterion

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
