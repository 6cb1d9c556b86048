"""The runs of a spec: every grid combination and every random draw, × the seeds, each keyed.

A run's key is a stable hash (SHA-256 of the canonical JSON of scenario, parameters and seed,
16 hex digits): the same run in another spec, another order or another session has the same
key, so a table that has its row skips it. Random draws come from one `numpy` generator per
block seeded by the block's ``seed`` and are rounded to 6 significant digits (readable, and the
same text in the table as in the key). Pure.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from firmware_emu.sweep.axes import axis, canonical
from firmware_emu.sweep.spec import Block, Dist, SweepSpec


@dataclass(frozen=True)
class RunTask:
    """One run: what a worker needs (picklable), and where it came from."""

    key: str
    scenario: str
    params: dict[str, Any]  # canonical values by axis name, without the scenario
    seed: int
    block: str = ""  # "grid[0]" or the block's label
    log_dir: str | None = None  # write the run's MCAP here (on the worker's file system)


def run_key(scenario: str, params: Mapping[str, Any], seed: int) -> str:
    text = json.dumps(
        {"scenario": scenario, "params": dict(params), "seed": seed},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _round(x: float) -> float:
    return float(f"{x:.6g}")


def _draw(name: str, d: Dist, rng: np.random.Generator) -> Any:
    if d.kind == "integer":
        v: Any = int(rng.integers(int(d.low), int(d.high) + 1))
    elif d.kind == "log_uniform":
        v = _round(math.exp(rng.uniform(math.log(d.low), math.log(d.high))))
    else:
        v = _round(rng.uniform(d.low, d.high))
    return canonical(axis(name), v)


def points(block: Block) -> list[dict[str, Any]]:
    """The parameter points of a block (scenario included), in order."""
    names = sorted(block.values)
    if block.kind == "grid":
        combos = itertools.product(*(block.values[n] for n in names))
        return [dict(zip(names, c, strict=True)) for c in combos]
    rng = np.random.default_rng(block.seed)
    out = []
    for _ in range(block.draws):
        p: dict[str, Any] = {}
        for n in names:
            vals = block.values[n]
            p[n] = vals[int(rng.integers(len(vals)))] if len(vals) > 1 else vals[0]
        for n in sorted(block.dists):
            p[n] = _draw(n, block.dists[n], rng)
        out.append(p)
    return out


def make_task(
    scenario: str, params: Mapping[str, Any], seed: int, block: str = "", log_dir: str | None = None
) -> RunTask:
    p = {k: params[k] for k in sorted(params)}
    return RunTask(run_key(scenario, p, seed), scenario, p, seed, block, log_dir)


def plan(spec: SweepSpec, log_dir: str | None = None) -> list[RunTask]:
    """Every run of ``spec`` once (a run two blocks share is kept at its first place)."""
    blocks = spec.blocks or (Block("grid", 0, {"scenario": [spec.scenario]}),)
    tasks: dict[str, RunTask] = {}
    for b in blocks:
        label = b.label or f"{b.kind}[{b.index}]"
        for point in points(b):
            params = {**spec.fixed, **point}
            scenario = params.pop("scenario")
            for seed in spec.seeds:
                t = make_task(scenario, params, seed, label, log_dir)
                tasks.setdefault(t.key, t)
    return list(tasks.values())
