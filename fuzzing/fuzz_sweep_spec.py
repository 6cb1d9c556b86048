"""atheris target: the sweep and tune spec parsers (firmware_emu/sweep/spec.py `parse_spec`,
firmware_emu/tune/spec.py `parse_tune_spec`; both on `SpecReader`, `KeyLines` and `flatten`).

Input, by its first byte: even, the rest is the bytes of a spec file (seeds: sweeps/*.toml and
the tests' specs); odd, the rest drives a TOML writer from fragments (every key both parsers
know, every axis with a value of its own kind or of another, distribution tables, nested
tables and arrays, dotted and quoted keys, numbers at the edges of float and int64, dates,
U+2028 in comments), because byte-level mutation seldom keeps TOML well-formed. Both parsers
see every input: the text the CLI's `_read_spec` gives (`firmware-emu sweep SPEC` and `tune
SPEC` read the file so), and if it differs, the bytes decoded with U+FFFD (the API).

Property (what a user sees): `parse_spec` then `plan` (both inside the CLI's ``except
SweepError``), and `parse_tune_spec` (``except (SweepError, TuneError)``), return or raise
those; anything else is a traceback and a finding. A `SpecError` has a reason and a line in
the document (1..lines). A spec that parses gives the same spec parsed again; canonical values
in every block; a run count (points × seeds) within the spec cap; below 2,000 runs, each
block's points are its grid product or its draws, every drawn value inside its range (after
plan's 6-digit rounding) and of its axis' type, every point at every seed, keys unique and the
plan deterministic. A tune spec: its defaults inside the search space, Optuna's distributions
built from it contain them (the enqueued first trial), a fingerprint and the default trial's
runs.

A file that is not UTF-8 is refused by `_read_spec` itself (a `SpecError`, finding 15 in
fuzzing/README.md). Not fixed: `plan` rounds draws to 6 digits after drawing, so draws are
checked against the rounded bounds.

    .venv/bin/python fuzzing/fuzz_sweep_spec.py [libFuzzer flags] [corpus dirs]
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import atheris
import numpy  # noqa: F401  (what the axes and plans stand on, imported uninstrumented)
import optuna.distributions  # noqa: F401

import firmware_emu.autopilot.params
import firmware_emu.scenarios
import firmware_emu.sim.runner  # noqa: F401
from firmware_emu.link.params import PRESETS

with atheris.instrument_imports(include=["firmware_emu.sweep", "firmware_emu.tune", "tomllib"]):
    from firmware_emu.sweep.axes import (
        AXES,
        CLOSED_LOOP,
        PER_AXIS_FW,
        SCHEDULES,
        axis,
        canonical,
    )
    from firmware_emu.sweep.errors import SpecError, SweepError
    from firmware_emu.sweep.plan import _round, plan, points
    from firmware_emu.sweep.spec import DISTS, MAX_RUNS, Block, SweepSpec, parse_spec
    from firmware_emu.tune.errors import TuneError
    from firmware_emu.tune.spec import OBJECTIVE, TuneSpec, parse_tune_spec
    from firmware_emu.tune.study import _distributions, fingerprint, trial_tasks

from firmware_emu.cli.sweep import _read_spec  # the CLI's read (not instrumented)

_TMP = Path(tempfile.mkdtemp(prefix="ql-fuzz-spec-")) / "spec.toml"
PLAN_MAX = 2000  # runs planned and checked one by one; above, only counted

_AXES = sorted(AXES)
_WORDS = (*CLOSED_LOOP, "luukkonen2011", "hoover", *sorted(PRESETS), *SCHEDULES, "success",
          "capture_time_s", "quad1.rms_error_m", "c.x", "", "on", "label")  # fmt: skip
_FLOATS = ("1.0", "0.5", "2.5", "-0.0", "0", "inf", "-inf", "nan", "1e308", "-1.7e308", "5e-324",
           "1e-7", "1.0000001", "0.1234567", "3.0", "1.5e3", "1_000.0")  # fmt: skip
_INTS = ("0", "1", "2", "3", "-1", "10", "0x10", "0o7", "0b11", "9007199254740993",
         "9223372036854775807", "-9223372036854775808", "100000000", "1" + "0" * 400,
         "1" + "0" * 4400)  # fmt: skip
_RANGES = ("0, 1000", "-1000, 1000", "0.001, 1e6", "1, 200000", "-1.7e308, 1.7e308",
           "0, 9223372036854775807", "-9223372036854775808, 0", "1e-300, 1e300",
           "1.0000001, 1.0000002", "9007199254740993, 9007199254740995", "-inf, 1")  # fmt: skip
_DATES = ("1979-05-27T07:32:00Z", "1979-05-27", "07:32:00", "1979-05-27 07:32:00.5")
_HEADERS = ("[fixed]", "[[grid]]", "[[random]]", "[grid]", "[random]", "[search]", "[objective]",
            "[grid.fw]", "[[grid.link]]", "[fixed.link]", "[search.intercept.dock]",
            "[fixed.kp]", "[random.kp]", "[[fixed]]", "[grid.scenario]")  # fmt: skip
_BLOCK_KEYS = ("label", "draws", "seed", "scenario")
_SUFFIX = (".x", ".y", ".z", ".xy", ".w", ".uniform")
_APPLIES = {  # the axes each scenario takes
    sc: tuple(a for a in _AXES if a != "scenario" and sc in (AXES[a].scenarios or CLOSED_LOOP))
    for sc in CLOSED_LOOP
}
_METRICS = ("success", "capture_time_s", "quad1.rms_error_m", "c.x", "m.y", "", "1")


def _pick(fdp: atheris.FuzzedDataProvider, seq: Sequence[str]) -> str:
    return seq[fdp.ConsumeIntInRange(0, len(seq) - 1)]


def _string(s: str) -> str:
    return json.dumps(s)  # a TOML basic string (JSON escapes are TOML's)


def _number(fdp: atheris.FuzzedDataProvider) -> str:
    k = fdp.ConsumeIntInRange(0, 4)
    if k == 0:
        return _pick(fdp, _FLOATS)
    if k == 1:
        return _pick(fdp, _INTS)
    if k == 2:
        return str(fdp.ConsumeIntInRange(-5, 50))
    if k == 3:
        x = fdp.ConsumeRegularFloat()
        return repr(x) if math.isfinite(x) else "inf"
    return repr(fdp.ConsumeProbability() * 10)


def _typed(fdp: atheris.FuzzedDataProvider, name: str) -> str:
    """A value of the axis' own kind (mostly right, for depth)."""
    ax = AXES.get(name.rpartition(".")[0] if name.endswith((".x", ".y", ".z", ".xy")) else name)
    kind = "number" if ax is None or name != ax.name else ax.kind
    if kind == "choice" and ax is not None:
        return _string(_pick(fdp, ax.choices))
    if kind == "bool":
        return _pick(fdp, ["true", "false"])
    if kind == "int":
        return str(fdp.ConsumeIntInRange(0, 200000))
    if kind in ("gain", "vector") and fdp.ConsumeBool():
        return "[" + ", ".join(_number(fdp) for _ in range(fdp.ConsumeIntInRange(1, 4))) + "]"
    return _number(fdp)


def _dist(fdp: atheris.FuzzedDataProvider, name: str) -> str:
    kind = _pick(fdp, [*DISTS, *DISTS, "normal"])
    n = fdp.ConsumeIntInRange(0, 3) if fdp.ConsumeProbability() < 0.1 else 2
    if n == 2 and fdp.ConsumeProbability() < 0.3:  # wide (holds a tune default), or at an edge
        lo_hi = _pick(fdp, _RANGES)
    else:
        vals = (_number(fdp) if fdp.ConsumeBool() else _typed(fdp, name) for _ in range(n))
        lo_hi = ", ".join(vals)
    extra = f", {kind} = [1, 2]" if fdp.ConsumeProbability() < 0.05 else ""
    return f"{{{kind} = [{lo_hi}]{extra}}}"


def _value(fdp: atheris.FuzzedDataProvider, name: str, depth: int = 0) -> str:
    k = fdp.ConsumeIntInRange(0, 99)
    if k < 40 or k >= 95:
        return _typed(fdp, name)
    if k < 60:  # a grid's list of values of the axis' kind
        items = [_typed(fdp, name) for _ in range(fdp.ConsumeIntInRange(0, 5))]
        return "[" + ", ".join(items) + "]"
    if k < 70:
        return _dist(fdp, name)
    if k < 73:
        return _number(fdp)
    if k < 75:
        return _pick(fdp, ["true", "false"])
    if k < 78:
        return _string(_pick(fdp, _WORDS))
    if k == 78:
        return _string(fdp.ConsumeUnicodeNoSurrogates(6))
    if k < 83 and depth < 3:
        items = [_value(fdp, name, depth + 1) for _ in range(fdp.ConsumeIntInRange(0, 4))]
        return "[" + ", ".join(items) + "]"
    if k < 86 and depth < 3:
        n = fdp.ConsumeIntInRange(0, 3)
        kv = [f"{_key(fdp, _AXES)} = {_value(fdp, name, depth + 1)}" for _ in range(n)]
        return "{" + ", ".join(kv) + "}"
    if k == 86:
        return _pick(fdp, _DATES)
    if k == 87:  # nested: about MAX_DEPTH, or past the interpreter's recursion limit
        n = fdp.ConsumeIntInRange(28, 36) if fdp.ConsumeBool() else fdp.ConsumeIntInRange(1, 1200)
        o, c = ("[", "]") if fdp.ConsumeBool() else ("{a = ", "}")
        return o * n + "1" + c * n
    if k == 88:
        return "'" + _pick(fdp, _WORDS) + "'"
    if k == 89:
        return '"""a\u2028b\nc"""'
    return "[" + ", ".join(_dist(fdp, name) for _ in range(fdp.ConsumeIntInRange(1, 2))) + "]"


def _key(fdp: atheris.FuzzedDataProvider, pool: Sequence[str]) -> str:
    name = _pick(fdp, pool)
    if fdp.ConsumeProbability() < 0.2:
        name += _pick(fdp, _SUFFIX)
    k = fdp.ConsumeIntInRange(0, 19)
    if k == 0 and len(name) > 1:  # a typo
        i = fdp.ConsumeIntInRange(0, len(name) - 1)
        name = name[:i] + name[i + 1 :]
    if ("." in name and k < 12) or k == 12:
        return _string(name)  # "fw.rate_p_us" = …
    if k == 13:
        return "'" + name + "'"
    if k == 14:
        return '"' + name.replace("_", "\\u005f") + '"'  # the same key, escaped
    return name  # bare; dotted: nested tables (flatten joins them)


def _objective(fdp: atheris.FuzzedDataProvider) -> list[str]:
    if fdp.ConsumeProbability() < 0.6:  # well-formed
        if fdp.ConsumeBool():
            return [f"minimize = {_string(_pick(fdp, _METRICS))}"]
        out = ['maximize = "success"']
        if fdp.ConsumeBool():
            then = _pick(fdp, ["then_minimize", "then_maximize"])
            out.append(f"{then} = {_string(_pick(fdp, _METRICS))}")
        if fdp.ConsumeBool():
            out.append(f"scale = {_number(fdp)}")
        return out
    out = []
    for _ in range(fdp.ConsumeIntInRange(0, 4)):
        v = _string(_pick(fdp, _METRICS)) if fdp.ConsumeBool() else _value(fdp, "scale")
        out.append(f"{_pick(fdp, OBJECTIVE)} = {v}")
    return out


def _header(fdp: atheris.FuzzedDataProvider) -> str:
    k = fdp.ConsumeIntInRange(0, 99)
    if k < 25:
        return "[[grid]]"
    if k < 50:
        return "[[random]]"
    if k < 60:
        return "[fixed]"
    if k < 70:
        return "[search]"
    if k < 78:
        return "[objective]"
    if k < 97:
        return _pick(fdp, _HEADERS)
    return f"[{_key(fdp, _AXES)}]"


def _plausible(fdp: atheris.FuzzedDataProvider, header: str, scenario: str) -> str:
    """An axis of the scenario with a value of its kind, as the block takes it."""
    name = _pick(fdp, _APPLIES.get(scenario, _AXES))
    if (AXES[name].kind == "gain" or name in PER_AXIS_FW) and fdp.ConsumeProbability() < 0.3:
        name += _pick(fdp, _SUFFIX[:4])
    key = _string(name) if "." in name else name
    kind = "number" if name not in AXES else AXES[name].kind
    if (
        header in ("[[random]]", "[search]")
        and kind not in ("bool", "choice")
        and fdp.ConsumeBool()
    ):
        if fdp.ConsumeBool():
            lo_hi = _pick(fdp, _RANGES)
        else:
            lo = fdp.ConsumeIntInRange(0, 100) if kind == "int" else fdp.ConsumeProbability() * 5
            lo_hi = f"{lo!r}, {lo + fdp.ConsumeIntInRange(1, 100)!r}"
        dist = "integer" if kind == "int" else _pick(fdp, DISTS)
        return f"{key} = {{{dist} = [{lo_hi}]}}"
    if header in ("[fixed]", "") or (header == "[[random]]" and fdp.ConsumeBool()):
        return f"{key} = {_typed(fdp, name)}"
    items = [_typed(fdp, name) for _ in range(fdp.ConsumeIntInRange(1, 3))]
    return f"{key} = [{', '.join(items)}]"


def _structured(fdp: atheris.FuzzedDataProvider) -> bytes:
    hostile = fdp.ConsumeProbability()  # the share of entries that are anything
    lines: list[str] = []
    scenario = _pick(fdp, _WORDS[:8] if fdp.ConsumeProbability() < hostile else CLOSED_LOOP)
    if fdp.ConsumeProbability() < 0.95:
        lines.append(f"scenario = {_string(scenario)}")
    if fdp.ConsumeProbability() < 0.95:
        seeds = fdp.ConsumeIntInRange(1, 4)
        hostile_seeds = fdp.ConsumeProbability() < hostile
        lines.append(f"seeds = {_value(fdp, 'seeds') if hostile_seeds else seeds}")
    tune = fdp.ConsumeProbability() < 0.3  # a tune spec's tables: fixed, search, objective
    for key in ("trials", "sampler_seed") if tune else ("name", "out"):
        if fdp.ConsumeBool():
            lines.append(f"{key} = {_value(fdp, key)}")
    n_tables = 3 if tune and hostile < 0.5 else fdp.ConsumeIntInRange(0, 3 if tune else 6)
    headers: set[str] = set()
    for i in range(n_tables):
        header = _header(fdp) if not tune else ("[fixed]", "[search]", "[objective]")[i % 3]
        if header in headers and "[[" not in header and fdp.ConsumeProbability() >= hostile:
            continue  # a table declared twice: not valid TOML
        headers.add(header)
        lines.append(header)
        if header == "[objective]":
            lines += _objective(fdp)
            continue
        if "random" in header and fdp.ConsumeProbability() < 0.9:
            lines.append(f"draws = {_pick(fdp, ['1', '3', '8', '0', '1.5', '2000'])}")
        keys: set[str] = set()
        for _ in range(fdp.ConsumeIntInRange(0, 4)):
            if fdp.ConsumeProbability() >= hostile:
                entry = _plausible(fdp, header, scenario)
                if entry.partition(" = ")[0] not in keys:
                    keys.add(entry.partition(" = ")[0])
                    lines.append(entry)
                continue
            name = _key(fdp, _AXES if fdp.ConsumeProbability() < 0.9 else _BLOCK_KEYS)
            lines.append(f"{name} = {_value(fdp, name.strip(chr(34) + chr(39)))}")
        if fdp.ConsumeProbability() < 0.1:
            lines.append(_pick(fdp, ["# \u2028 x", "", "  # \x85", "\t"]))
    if fdp.remaining_bytes() and fdp.ConsumeProbability() < 0.1 * hostile:
        lines.insert(fdp.ConsumeIntInRange(0, len(lines)), fdp.ConsumeUnicodeNoSurrogates(16))
    eol = "\r\n" if fdp.ConsumeProbability() < 0.1 else "\n"
    return (eol.join(lines) + eol).encode()


def _refusal(e: Exception, text: str) -> None:
    assert isinstance(e, SweepError | TuneError), repr(e)
    if isinstance(e, SpecError):
        assert e.reason and isinstance(e.reason, str), repr(e)
        n_lines = text.count("\n") + 1
        assert 1 <= e.line <= n_lines, f"line {e.line} of {n_lines}: {e}"


def _canonical(name: str, v: Any) -> None:
    assert canonical(axis(name), v) == v, (name, v)


def _check_sweep(spec: SweepSpec) -> None:
    seeds = spec.seeds
    assert seeds and len(set(seeds)) == len(seeds) and all(s >= 0 for s in seeds), seeds
    assert spec.scenario in CLOSED_LOOP
    for k, v in spec.fixed.items():
        _canonical(k, v)
    count = 0
    for b in spec.blocks:
        assert b.values.get("scenario") and all(s in CLOSED_LOOP for s in b.values["scenario"])
        for name, vals in b.values.items():
            assert vals, (b, name)
            for v in vals:
                _canonical(name, v)
        if b.kind == "grid":
            assert not b.dists
            count += math.prod(len(v) for v in b.values.values())
        else:
            assert b.draws >= 1
            for d in b.dists.values():
                assert d.kind in DISTS and math.isfinite(d.low) and math.isfinite(d.high)
                assert d.low < d.high, d
            count += b.draws
    runs = max(count, 1) * len(seeds)
    assert runs <= MAX_RUNS, runs
    if runs > PLAN_MAX:
        return
    for b in spec.blocks:
        pts = points(b)
        assert len(pts) == (b.draws if b.kind == "random" else _grid_count(b)), (b, len(pts))
        for p in pts:
            assert set(p) == set(b.values) | set(b.dists), p
            for name, v in p.items():
                if name in b.values:
                    assert v in b.values[name], (name, v)
                    continue
                _canonical(name, v)
                d = b.dists[name]
                lo, hi = (d.low, d.high) if d.kind == "integer" else (_round(d.low), _round(d.high))
                assert lo <= v <= hi, (name, v, d)
    tasks = plan(spec)
    assert [t.key for t in plan(spec)] == [t.key for t in tasks]
    assert len({t.key for t in tasks}) == len(tasks) <= runs
    by_point: dict[str, set[int]] = {}
    for t in tasks:
        assert t.scenario in CLOSED_LOOP and "scenario" not in t.params
        for k, v in t.params.items():
            _canonical(k, v)
        point = json.dumps([t.scenario, t.params], sort_keys=True)
        by_point.setdefault(point, set()).add(t.seed)
    assert all(s == set(seeds) for s in by_point.values()), "a point without every seed"


def _grid_count(b: Block) -> int:
    return math.prod(len(v) for v in b.values.values())


def _check_tune(spec: TuneSpec) -> None:
    assert spec.search and set(spec.defaults) == set(spec.search)
    assert spec.trials >= 1 and spec.sampler_seed >= 0 and spec.seeds
    assert spec.objective.scale > 0
    for name, d in spec.search.items():
        dv = spec.defaults[name]
        if d.kind == "choice":
            assert d.choices and dv in d.choices, (name, dv, d)
        else:
            assert math.isfinite(d.low) and math.isfinite(d.high) and d.low <= dv <= d.high
    for name, dist in _distributions(spec).items():
        internal = dist.to_internal_repr(spec.defaults[name])
        assert dist._contains(internal), (name, spec.defaults[name], dist)
    json.loads(fingerprint(spec))
    assert len(trial_tasks(spec, spec.defaults)) == len(spec.seeds)


def _parse(text: str) -> None:
    try:
        spec = parse_spec(text, "s.toml")
        _check_sweep(spec)
    except (SweepError, TuneError) as e:
        _refusal(e, text)
    else:
        assert parse_spec(text, "s.toml") == spec
    try:
        tspec = parse_tune_spec(text, "t.toml")
    except (SweepError, TuneError) as e:
        _refusal(e, text)
    else:
        assert parse_tune_spec(text, "t.toml") == tspec
        _check_tune(tspec)


def check(data: bytes) -> None:
    structured = bool(data) and data[0] & 1
    body = _structured(atheris.FuzzedDataProvider(data[1:])) if structured else data[1:]
    with open(_TMP, "wb") as f:
        f.write(body)
    try:
        text: str | None = _read_spec(_TMP)
    except SpecError as e:  # not UTF-8: refused by the CLI's read, with a line in the file
        assert 1 <= e.line <= body.count(b"\n") + 1, (e.line, str(e))
        text = None
    if text is not None:
        _parse(text)
    api = body.decode("utf-8", errors="replace")
    if api != text:
        _parse(api)


def main() -> None:
    atheris.Setup(sys.argv, check)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
