"""One run's parameters applied to its scenario: the variant that `benchmarks/coupling_sweep.py`
used to build by hand, for any axis of `axes.AXES`.

Pure: a scenario name, canonical parameters (`axes.canonical`) and a seed in; the
`ScenarioSpec` and `SimConfig` that `sim.run_scenario` flies out. A value the scenario cannot
take (a rate off the 200/N grid, a wrong-shaped `fw.` field) raises `SimSetupError` here, in the
run, which the executor records as that run's error row.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.link.params import PRESETS
from firmware_emu.link.setup import LinkSetup
from firmware_emu.scenarios import get_scenario
from firmware_emu.scenarios.base import ScenarioSpec
from firmware_emu.scenarios.coupling import intercept, with_coupling
from firmware_emu.sim.errors import SimSetupError
from firmware_emu.sim.overrides import check_fw_overrides, with_gains, with_hl_rate
from firmware_emu.sim.runner import SimConfig
from firmware_emu.sweep.axes import component
from groundstation.control.pd import PDGains
from groundstation.control.schedule import GainSchedule, Stage
from groundstation.scenarios.catalogue import DOCK, LAUNCH

FIXED_SCHEDULES = {
    "off-aggressive": GainSchedule.fixed("off-aggressive", DOCK),  # docking gains throughout
    "off-low": GainSchedule.fixed("off-low", LAUNCH),  # launch gains throughout
}
_COUPLING_BOOLS = ("lower_active", "wake", "downwash_ff", "magnet")


def _gains(v: Any) -> tuple[float, ...]:
    return tuple(float(x) for x in v) if isinstance(v, list) else (float(v),) * 3


def _stage_gains(schedule: GainSchedule, p: Mapping[str, Any]) -> GainSchedule:
    stages: list[Stage] = []
    for st in schedule.stages:
        kp, kd = p.get(f"intercept.{st.name}.kp"), p.get(f"intercept.{st.name}.kd")
        if kp is None and kd is None:
            stages.append(st)
            continue
        g = PDGains(
            kp=st.gains.kp if kp is None else _gains(kp),  # type: ignore[arg-type]
            kd=st.gains.kd if kd is None else _gains(kd),  # type: ignore[arg-type]
        )
        stages.append(dataclasses.replace(st, gains=g))
    return dataclasses.replace(schedule, stages=tuple(stages))


def _coupling(spec: ScenarioSpec, p: Mapping[str, Any]) -> ScenarioSpec:
    cs = spec.coupling
    if cs is None:
        return spec
    changes: dict[str, Any] = {k: p[k] for k in _COUPLING_BOOLS if k in p}
    if p.get("trim") is False:
        changes["trim"] = None
    sched = p.get("schedule", "on")
    stage_keys = [k for k in p if k.startswith("intercept.")]
    if sched != "on":
        if stage_keys:
            raise SimSetupError(f"{', '.join(stage_keys)} need schedule = 'on', not {sched!r}")
        changes["schedule"] = FIXED_SCHEDULES[sched]
    elif stage_keys:
        changes["schedule"] = _stage_gains(cs.schedule, p)
    if "yaw_offset_deg" in p:
        rad = math.radians(p["yaw_offset_deg"])
        changes["intercept"] = dataclasses.replace(cs.intercept, yaw_offset_rad=rad)
    return with_coupling(spec, **changes) if changes else spec


def _link(spec: ScenarioSpec, p: Mapping[str, Any]) -> ScenarioSpec:
    fields = {k[5:]: v for k, v in p.items() if k.startswith("link.") and k != "link.preset"}
    preset = p.get("link.preset", spec.link.preset)
    if "link.preset" not in p and not fields:
        return spec
    base = PRESETS[preset] if "link.preset" in p else spec.link.link_params()
    params = dataclasses.replace(base, **fields) if fields else None
    return dataclasses.replace(spec, link=LinkSetup(spec.link.protocol, preset, params))


def base_scenario(scenario: str, params: Mapping[str, Any]) -> ScenarioSpec:
    """The scenario before any parameter but the target's speed is applied."""
    if "target_speed_m_s" in params:
        return intercept(
            turn=scenario == "intercept-maneuver", speed_m_s=params["target_speed_m_s"]
        )
    return get_scenario(scenario)


def default_value(spec: ScenarioSpec, name: str) -> Any:
    """What ``spec`` flies for axis ``name`` when the run does not set it (canonical: a gain
    as a list of three), or None for what has no single default (link faults of a preset)."""
    comp = component(name)
    if comp is not None:
        vec = default_value(spec, comp[0])
        return None if vec is None else float(vec[comp[1][0]])
    if name in ("kp", "kd"):
        return [float(x) for x in getattr(spec.gains, name)]
    if name.startswith("intercept.") and spec.coupling is not None:
        _, stage, g = name.split(".")
        st = spec.coupling.schedule.stages[spec.coupling.schedule.index(stage)]
        return [float(x) for x in getattr(st.gains, g)]
    if name.startswith("fw."):
        v = getattr(autopilot_params_for(spec.vehicles[0].params), name[3:])
        return [float(x) for x in v] if isinstance(v, tuple) else float(v)
    if name.startswith("link."):
        return (
            spec.link.preset
            if name == "link.preset"
            else getattr(spec.link.link_params(), name[5:])
        )
    if name == "hl_rate_hz":
        return float(spec.hl_rate_hz)
    if name == "duration_s":
        return float(spec.flight_s)
    if name == "calibration_s":
        return spec.calibration_s
    if name == "yaw_offset_deg" and spec.coupling is not None:
        return math.degrees(spec.coupling.intercept.yaw_offset_rad)
    if spec.coupling is not None and name in (*_COUPLING_BOOLS, "trim", "schedule"):
        if name == "schedule":
            return "on"
        return spec.coupling.trim is not None if name == "trim" else getattr(spec.coupling, name)
    return None


def resolve(spec: ScenarioSpec, params: Mapping[str, Any]) -> dict[str, Any]:
    """``params`` with component axes (``kp.z``) folded into their vectors, and a single number
    for a per-axis ``fw.`` field spread to every axis (as ``kp = 2`` is)."""
    out: dict[str, Any] = {}
    for k, v in params.items():
        comp = component(k)
        if comp is None:
            out.setdefault(k, v)
            continue
        base, idx = comp
        vec = out.get(base, params.get(base, default_value(spec, base)))
        vec = list(vec) if isinstance(vec, list) else [vec] * 3
        for i in idx:
            vec[i] = v
        out[base] = vec
    for k, v in out.items():
        if k.startswith("fw.") and not isinstance(v, list):
            d = default_value(spec, k)
            if isinstance(d, list):
                out[k] = [v] * len(d)
    return out


def build_run(
    scenario: str, params: Mapping[str, Any], seed: int
) -> tuple[ScenarioSpec, SimConfig]:
    """The scenario with ``params`` applied, and the run's config (seed, duration, `fw.`)."""
    spec = base_scenario(scenario, params)
    params = resolve(spec, params)
    if "calibration_s" in params:
        spec = dataclasses.replace(spec, calibration_s=params["calibration_s"])
    spec = _coupling(spec, params)
    spec = _link(spec, params)
    kp, kd = params.get("kp"), params.get("kd")
    if kp is not None or kd is not None:
        spec = with_gains(
            spec, None if kp is None else _gains(kp), None if kd is None else _gains(kd)
        )
    if "hl_rate_hz" in params:
        spec = with_hl_rate(spec, params["hl_rate_hz"])
    fw = {
        k[3:]: tuple(v) if isinstance(v, list) else v
        for k, v in params.items()
        if k.startswith("fw.")
    }
    check_fw_overrides(spec, fw)
    duration = params.get("duration_s")
    return spec, SimConfig(seed=seed, flight_s=duration, fw_overrides=fw)
