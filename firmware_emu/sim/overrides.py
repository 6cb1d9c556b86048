"""What a lockstep run may change (`firmware-emu sim --kp/--kd/--hl-rate/--fw`), checked.

Pure: a scenario spec and overrides in, a changed spec or the autopilot's parameters out, or
`SimSetupError` with what is valid. `sim.run_scenario` applies them (`SimConfig.fw_overrides`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from firmware_emu.autopilot.params import AutopilotParams, autopilot_params_for
from firmware_emu.physics.vehicles import VehicleParams
from firmware_emu.scenarios.base import ScenarioSpec
from firmware_emu.sim.errors import SimSetupError
from groundstation.control.pd import PDGains

HL_RATE_MIN_HZ, HL_RATE_MAX_HZ = 10.0, 100.0  # the thesis's and the range
# Derived from the vehicle or fixed by the lockstep loop (it steps the autopilot at
# `SimConfig.ll_rate_hz` whatever its `rate_hz` says): not tunables of a run.
FW_FIXED = {
    "mixer": "derived from the vehicle's rotor geometry",
    "rate_hz": "the lockstep loop steps the autopilot at SimConfig.ll_rate_hz (200 Hz)",
}


def _finite_gains(name: str, vals: tuple[float, ...], strict: bool) -> tuple[float, float, float]:
    if len(vals) != 3:
        raise SimSetupError(f"--{name} needs 1 or 3 numbers (x, y, z), got {len(vals)}")
    bad = [v for v in vals if not math.isfinite(v) or v < 0.0 or (strict and v == 0.0)]
    if bad:
        need = "> 0" if strict else ">= 0"
        raise SimSetupError(f"--{name} gains must be finite and {need}; got {vals}")
    return (vals[0], vals[1], vals[2])


def with_gains(
    spec: ScenarioSpec,
    kp: tuple[float, ...] | None = None,
    kd: tuple[float, ...] | None = None,
) -> ScenarioSpec:
    """``spec`` with its ground-station position PD gains replaced (kp > 0, kd >= 0), in the
    scenario's gains and every vehicle's own. Coupling gain schedules are left as they are."""
    kp3 = None if kp is None else _finite_gains("kp", kp, strict=True)
    kd3 = None if kd is None else _finite_gains("kd", kd, strict=False)

    def swap(g: PDGains) -> PDGains:
        return PDGains(kp=kp3 or g.kp, kd=kd3 if kd3 is not None else g.kd)

    vehicles = tuple(
        vs if vs.gains is None else dataclasses.replace(vs, gains=swap(vs.gains))
        for vs in spec.vehicles
    )
    return dataclasses.replace(spec, gains=swap(spec.gains), vehicles=vehicles)


def with_hl_rate(spec: ScenarioSpec, hz: float, ll_rate_hz: float = 200.0) -> ScenarioSpec:
    """``spec`` with its high-level loop at ``hz``: 10–100 Hz, and a whole number of
    low-level ticks (the runner ticks the ground station every Nth one)."""
    if not (math.isfinite(hz) and HL_RATE_MIN_HZ <= hz <= HL_RATE_MAX_HZ):
        raise SimSetupError(
            f"--hl-rate must be {HL_RATE_MIN_HZ:g}–{HL_RATE_MAX_HZ:g} Hz (thesis: 10–20 Hz), "
            f"got {hz:g}"
        )
    n = ll_rate_hz / hz
    if abs(n - round(n)) > 1e-9:
        whole = [
            ll_rate_hz / k
            for k in range(2, int(ll_rate_hz // HL_RATE_MIN_HZ) + 1)
            if (ll_rate_hz / k).is_integer()
        ]
        lo, hi = ll_rate_hz / math.ceil(n), ll_rate_hz / math.floor(n)
        raise SimSetupError(
            f"--hl-rate {hz:g} Hz is not {ll_rate_hz:g} Hz / N (the ground station ticks every "
            f"Nth low-level step); nearest {lo:.4g} or {hi:.4g} Hz; whole rates: "
            + ", ".join(f"{r:g}" for r in sorted(whole))
        )
    return dataclasses.replace(spec, hl_rate_hz=float(hz))


def _same_shape(name: str, ref: Any, value: Any) -> None:
    if isinstance(ref, tuple):
        if not isinstance(value, tuple) or len(value) != len(ref):
            raise SimSetupError(
                f"--fw {name} needs {len(ref)} values like {','.join(f'{x:g}' for x in ref)}; "
                f"got {value!r}"
            )
        for r, v in zip(ref, value, strict=True):
            _same_shape(name, r, v)
    elif isinstance(value, bool) or not isinstance(value, int | float):
        raise SimSetupError(f"--fw {name} needs a number; got {value!r}")
    elif not math.isfinite(value):
        raise SimSetupError(f"--fw {name} must be finite; got {value!r}")


def autopilot_params_with(
    vehicle: VehicleParams, overrides: Mapping[str, Any] | None = None
) -> AutopilotParams:
    """The vehicle's tuned autopilot parameters with ``overrides`` (field → value, the shape
    of the field: three numbers for a per-axis field); refuses what a run cannot change."""
    base = autopilot_params_for(vehicle)
    if not overrides:
        return base
    known = {f.name for f in dataclasses.fields(AutopilotParams)}
    for name, value in overrides.items():
        if name not in known:
            raise SimSetupError(
                f"--fw {name}: not an AutopilotParams field; valid: {', '.join(sorted(known))}"
            )
        if name in FW_FIXED:
            raise SimSetupError(f"--fw {name} cannot be changed in a run: {FW_FIXED[name]}")
        _same_shape(name, getattr(base, name), value)
    fixed: dict[str, Any] = {
        k: (tuple(float(x) for x in v) if isinstance(v, tuple) else float(v))
        for k, v in overrides.items()
    }
    try:
        return dataclasses.replace(base, **fixed)
    except ValueError as e:
        raise SimSetupError(f"--fw: {e}") from None


def check_fw_overrides(spec: ScenarioSpec, overrides: Mapping[str, Any]) -> None:
    """Raise `SimSetupError` if ``overrides`` cannot apply to every vehicle of ``spec``."""
    for vs in spec.vehicles:
        autopilot_params_with(vs.params, overrides)
