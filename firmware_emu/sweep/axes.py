"""What a sweep may vary: the axis catalogue, and each value checked and made canonical.

An axis is a run parameter by name: the fields `firmware-emu sim` takes (``kp``, ``kd``,
``hl_rate_hz``, ``fw.FIELD``, ``calibration_s``, ``duration_s``), the link (``link.preset`` and
the `LinkParams` fault fields, ``link.loss_prob`` …), and the coupling scenarios' knobs that
`benchmarks/coupling_sweep.py` used to build by hand (``target_speed_m_s``, ``schedule``,
``lower_active``, ``wake``, ``downwash_ff``, ``trim``, ``magnet``, ``yaw_offset_deg``, and the
interception schedule's stage gains ``intercept.STAGE.kp``/``.kd``). `variant.build_run` applies
them. Pure: values in, canonical values (JSON-ready: float, int, bool, str, list of float) out.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass
from typing import Any

from firmware_emu.autopilot.params import AutopilotParams
from firmware_emu.link.params import PRESETS, LinkParams
from firmware_emu.scenarios import SCENARIOS
from firmware_emu.sim.overrides import FW_FIXED
from groundstation.scenarios.catalogue import INTERCEPT_SCHEDULE

CLOSED_LOOP = tuple(SCENARIOS)  # `luukkonen2011` is open loop: nothing to vary
COUPLING = ("static-coupling", "intercept", "intercept-maneuver")
SCHEDULES = ("on", "off-aggressive", "off-low")  # off: DOCK or LAUNCH gains throughout


@dataclass(frozen=True)
class Axis:
    """One parameter a run can vary. ``kind``: number, int, gain (one number or x,y,z),
    vector (number or list of numbers), bool, choice. ``scenarios``: where it applies (empty:
    every closed-loop scenario)."""

    name: str
    kind: str
    doc: str
    choices: tuple[str, ...] = ()
    scenarios: tuple[str, ...] = ()


_FIXED: tuple[Axis, ...] = (
    Axis("scenario", "choice", "the scenario", CLOSED_LOOP),
    Axis("kp", "gain", "ground-station position P gains [1/s²] (sim --kp)"),
    Axis("kd", "gain", "ground-station position D gains [1/s] (sim --kd)"),
    Axis("hl_rate_hz", "number", "high-level loop rate, 10–100 Hz and 200/N (sim --hl-rate)"),
    Axis("calibration_s", "number", "autopilot calibration delay after boot [s]"),
    Axis("duration_s", "number", "flight seconds (sim --duration)"),
    Axis("link.preset", "choice", "XBee link preset", tuple(sorted(PRESETS))),
    Axis("target_speed_m_s", "number", "the target's speed [m/s]", (), COUPLING[1:]),
    Axis("schedule", "choice", "the interception gain schedule", SCHEDULES, COUPLING),
    Axis("lower_active", "bool", "the lower's motors stay on once coupled", (), COUPLING),
    Axis("wake", "bool", "the world's wake model", (), COUPLING),
    Axis("downwash_ff", "bool", "the ground station's downwash feed-forward", (), COUPLING),
    Axis("trim", "bool", "the ground station's integral trim", (), COUPLING),
    Axis("magnet", "bool", "magnet pull before contact", (), COUPLING),
    Axis("yaw_offset_deg", "number", "the chaser's yaw offset from the target's [°]", (), COUPLING),
)
_LINK_INT = {"baud", "packet_bytes", "buffer_bytes"}


def _dynamic() -> tuple[Axis, ...]:
    out: list[Axis] = []
    for f in dataclasses.fields(LinkParams):
        if f.name in ("outages", "output_pacing"):
            continue  # windows are a list of pairs; pacing is the link's structure
        kind = "int" if f.name in _LINK_INT else "number"
        out.append(Axis(f"link.{f.name}", kind, "LinkParams field, replacing the preset's"))
    for f in dataclasses.fields(AutopilotParams):
        if f.name not in FW_FIXED:
            out.append(Axis(f"fw.{f.name}", "vector", "AutopilotParams field (sim --fw)"))
    for st in INTERCEPT_SCHEDULE.stages:
        for g in ("kp", "kd"):
            doc = f"the interception schedule's {st.name!r} stage {g} (schedule on)"
            out.append(Axis(f"intercept.{st.name}.{g}", "gain", doc, (), COUPLING))
    return tuple(out)


AXES: dict[str, Axis] = {a.name: a for a in (*_FIXED, *_dynamic())}


COMPONENTS = {"x": (0,), "y": (1,), "z": (2,), "xy": (0, 1)}  # of a per-axis (x, y, z) value
PER_AXIS_FW = frozenset(  # the `fw.` fields that are (x, y, z); the others are one number
    f"fw.{f.name}" for f in dataclasses.fields(AutopilotParams) if isinstance(f.default, tuple)
)


def component(name: str) -> tuple[str, tuple[int, ...]] | None:
    """``kp.z`` → ("kp", (2,)): a component axis of a gain or per-axis field; else None."""
    base, _, comp = name.rpartition(".")
    ax = AXES.get(base)
    if comp in COMPONENTS and ax is not None and (ax.kind == "gain" or base in PER_AXIS_FW):
        return base, COMPONENTS[comp]
    return None


def axis(name: str) -> Axis:
    """The axis called ``name`` (``NAME.x``/``.y``/``.z``/``.xy``: components of a gain or
    per-axis field, the others kept at the scenario's values); `KeyError` with the nearest
    names if there is none."""
    comp = component(name)
    if comp is not None:
        base = AXES[comp[0]]
        return Axis(name, "number", f"components {comp[1]} of {base.name}", (), base.scenarios)
    try:
        return AXES[name]
    except KeyError:
        near = difflib.get_close_matches(name, AXES, n=3, cutoff=0.6)
        hint = f"did you mean {', '.join(near)}? " if near else ""
        raise KeyError(
            f"unknown axis {name!r}; {hint}axes: "
            + ", ".join(a for a in AXES if "." not in a)
            + ", link.FIELD, fw.FIELD, intercept.STAGE.kp/kd, and NAME.x/.y/.z/.xy of "
            "per-axis values"
        ) from None


def _number(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"needs a number, got {v!r}")
    try:
        x = float(v)
    except OverflowError:  # an integer past float's range (tomllib's are unbounded)
        x = math.inf
    if not math.isfinite(x):
        raise ValueError(f"needs a finite number, got {v!r}")
    return x


def canonical(ax: Axis, value: Any) -> Any:
    """``value`` checked for ``ax`` and made canonical; `ValueError` with the reason."""
    if ax.kind == "number":
        return _number(value)
    if ax.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"needs a whole number, got {value!r}")
        return value
    if ax.kind == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"needs true or false, got {value!r}")
        return value
    if ax.kind == "choice":
        if value not in ax.choices:
            raise ValueError(f"needs one of {', '.join(ax.choices)}; got {value!r}")
        return value
    if isinstance(value, list):  # gain or vector
        if ax.kind == "gain" and len(value) != 3:
            raise ValueError(f"needs one number or three (x, y, z), got {len(value)}")
        if not value:
            raise ValueError("needs a number or a non-empty list of numbers")
        return [_number(x) for x in value]
    return _number(value)


def check_applies(ax: Axis, scenario: str) -> None:
    """`ValueError` if ``ax`` does not apply to ``scenario``."""
    if ax.scenarios and scenario not in ax.scenarios:
        raise ValueError(f"{ax.name} applies to {', '.join(ax.scenarios)} only, not {scenario}")
