"""A tune spec: the scenario, the seeds, the fixed parameters, the search space, the objective.

    name = "intercept-1.5"
    scenario = "intercept"
    seeds = 20
    trials = 40                    # trials to run (a resumed study adds this many more)
    sampler_seed = 0
    [fixed]
    target_speed_m_s = 1.5
    [search]                       # axes (see sweep.axes), a range or a list of choices each
    "intercept.dock.kp.xy" = {uniform = [2.0, 6.0]}
    "intercept.dock.kd.xy" = {uniform = [2.0, 5.0]}
    [objective]
    maximize = "success"           # or minimize/maximize = METRIC
    then_minimize = "capture_time_s"
    scale = 10.0                   # a typical size of the second metric (objective.py)

Every searched axis needs the scenario's default as one number inside its range: the default
gains are the study's first trial, so the best found is never worse than them. Checked before
anything runs, with the line (`sweep.SpecError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from firmware_emu.sweep.errors import SpecError
from firmware_emu.sweep.spec import Dist, SpecReader, flatten
from firmware_emu.sweep.variant import base_scenario, default_value
from firmware_emu.tune.objective import Objective

TOP = ("name", "scenario", "seeds", "trials", "sampler_seed", "out", "fixed", "search",
       "objective")  # fmt: skip
OBJECTIVE = ("maximize", "minimize", "then_minimize", "then_maximize", "scale")


@dataclass(frozen=True)
class TuneSpec:
    path: str
    name: str
    scenario: str
    seeds: tuple[int, ...]
    trials: int
    sampler_seed: int
    fixed: dict[str, Any]
    search: dict[str, Dist]
    defaults: dict[str, Any]  # the scenario's value of every searched axis
    objective: Objective
    out: str | None = None


def _metric(name: str) -> str:
    return name if name.startswith(("m.", "c.")) else f"m.{name}"


def _objective(r: SpecReader, d: Any) -> Objective:
    if not isinstance(d, dict):
        raise r.error("objective", "[objective] must be a table")
    r.only(d, "objective", OBJECTIVE)
    prim = [k for k in ("maximize", "minimize") if k in d]
    then = [k for k in ("then_minimize", "then_maximize") if k in d]
    if len(prim) != 1 or len(then) > 1:
        raise r.error("objective", "[objective] needs one of maximize/minimize (and at most one "
                      "then_minimize/then_maximize)")  # fmt: skip
    for k in (*prim, *then):
        if not isinstance(d[k], str) or not d[k]:
            raise r.error(f"objective.{k}", f"{k} needs a name (success or a metric)")
    primary = d[prim[0]]
    if then and primary != "success":
        raise r.error(f"objective.{then[0]}", "a second objective needs maximize = \"success\" "
                      "first (lexicographic over a discrete success rate)")  # fmt: skip
    if primary == "success" and prim[0] == "minimize":
        raise r.error("objective.minimize", 'minimize = "success": did you mean maximize?')
    scale = d.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not scale > 0:
        raise r.error("objective.scale", f"scale needs a number > 0, got {scale!r}")
    return Objective(
        primary if primary == "success" else _metric(primary),
        prim[0] == "maximize",
        _metric(d[then[0]]) if then else None,
        bool(then) and then[0] == "then_maximize",
        float(scale),
    )


def _int(r: SpecReader, d: dict[str, Any], key: str, default: int, low: int) -> int:
    v = d.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise r.error(key, f"{key} needs a whole number >= {low}, got {v!r}")
    return v


def parse_tune_spec(text: str, path: str = "<spec>") -> TuneSpec:
    """The checked tune spec; `SpecError` (line, reason) for anything wrong in it."""
    r = SpecReader(text, path)
    d = r.data
    r.only(d, "", TOP)
    for need in ("scenario", "seeds", "search", "objective"):
        if need not in d:
            raise SpecError(path, 1, f"a tune spec needs {need}")
    scenario = r.scenario(d["scenario"], "scenario")
    seeds = r.seeds(d["seeds"])
    fixed = r.fixed(d.get("fixed", {}), "fixed", (scenario,))
    if not isinstance(d["search"], dict) or not d["search"]:
        raise r.error("search", "[search] needs at least one axis = {uniform = [low, high]}")
    base = base_scenario(scenario, fixed)
    search: dict[str, Dist] = {}
    defaults: dict[str, Any] = {}
    for name, v in flatten(d["search"]).items():
        at = f"search.{name}"
        if name in fixed:
            raise r.error(at, f"{name} is both fixed and searched")
        if isinstance(v, dict):
            dist = r.dist(name, v, at, (scenario,))
        elif isinstance(v, list) and v:
            dist = Dist("choice", choices=tuple(r.value(name, x, at, (scenario,)) for x in v))
        else:
            raise r.error(at, f"{name}: a searched axis is {{uniform = [low, high]}} (or "
                          "log_uniform, integer) or a non-empty list of choices")  # fmt: skip
        dv = default_value(base, name)
        if isinstance(dv, list) and len(set(dv)) == 1:
            dv = dv[0]
        if dv is None or isinstance(dv, list):
            hint = f" ({dv}); search {name}.xy and {name}.z instead" if isinstance(dv, list) else ""
            raise r.error(at, f"{name}: the scenario's default is not one value{hint}")
        inside = dv in dist.choices if dist.kind == "choice" else dist.low <= dv <= dist.high
        if not inside:
            raise r.error(at, f"{name}: the scenario's default {dv!r} is outside the search "
                          "space; widen it (the default is the study's first trial)")  # fmt: skip
        search[name], defaults[name] = dist, dv
    out = d.get("out")
    if out is not None and not isinstance(out, str):
        raise r.error("out", f"out needs a path, got {out!r}")
    return TuneSpec(
        path=path,
        name=str(d.get("name") or scenario),
        scenario=scenario,
        seeds=seeds,
        trials=_int(r, d, "trials", 20, 1),
        sampler_seed=_int(r, d, "sampler_seed", 0, 0),
        fixed=fixed,
        search=search,
        defaults=defaults,
        objective=_objective(r, d["objective"]),
        out=out,
    )
