"""A sweep spec: a small TOML file naming the scenario, the seeds and the axes to vary, checked.

    name = "hover-gains"
    scenario = "hover"            # the default of every block; a block may set or vary it
    seeds = 5                     # seeds 0..4; or a list: [0, 3, 7]
    [fixed]                       # every run
    calibration_s = 1.0
    [[grid]]                      # every combination of its lists (a list-valued parameter
    kp = [1.0, 2.0, 3.0]          # such as kp = [[1, 1, 2]] is a list of one value)
    "fw.rate_p_us" = [[18, 18, 70], [12, 12, 70]]
    [[random]]                    # `draws` seeded draws: uniform / log_uniform / integer
    draws = 8                     # ranges, a list (one of them), or a fixed value
    seed = 1
    kd = {uniform = [1.0, 3.0]}

The runs are the union of the blocks (each × the seeds); no block: one point. tomllib gives no
line numbers for values, so `KeyLines` finds each key's line in the text itself (a key inside
an inline table or a sub-table reports the nearest enclosing key or header). Everything wrong
(syntax, an unknown key or axis, a wrong type, an empty list, an axis the scenario lacks) is a
`SpecError` with the line and the reason, raised before anything runs; so are a spec that
plans more than `MAX_RUNS` runs and one nested deeper than `MAX_DEPTH`. Pure: text in.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from typing import Any

from firmware_emu.sweep.axes import (
    AXES,
    CLOSED_LOOP,
    COMPONENTS,
    axis,
    canonical,
    check_applies,
    component,
)
from firmware_emu.sweep.errors import SpecError

DISTS = ("uniform", "log_uniform", "integer")
MAX_RUNS = 1_000_000  # runs one spec may plan (its blocks' points × its seeds)
_PART = r"[A-Za-z0-9_\-]+|\"(?:[^\"\\]|\\.)*\"|'[^']*'"  # bare, "basic" (escapes), 'literal'
_HEADER = re.compile(r"^\s*(\[\[|\[)((?:\"(?:[^\"\\]|\\.)*\"|'[^']*'|[^\]\"'])*)\]\]?\s*(#.*)?$")
_KEY = re.compile(rf"^\s*((?:{_PART})(?:\s*\.\s*(?:{_PART}))*)\s*=")


def _key_parts(text: str) -> list[str]:
    return [_unquote(p) for p in re.findall(rf"{_PART}|[^.\"'\s]+", text)]


def _unquote(part: str) -> str:
    if part.startswith('"'):
        if "\\" not in part:
            return part[1:-1]
        try:  # the escapes a basic string and a quoted key share: "downwash\u005fff"
            return str(tomllib.loads(f"k = {part}")["k"])
        except tomllib.TOMLDecodeError:
            return part[1:-1]
    return part[1:-1] if part.startswith("'") else part


def _up(path: str) -> str:
    """The enclosing path: ``grid[1]`` → ``grid``, ``grid[1].kp`` → ``grid[1]``."""
    return (
        path[: path.rindex("[")] if path.endswith("]") and "[" in path else path.rpartition(".")[0]
    )


class KeyLines:
    """Where each key and table header is in a TOML text: ``line("grid[1].kp")``; a table
    array's elements are numbered from 0. Keys are flattened with dots, so ``fw.x = 1``,
    ``"fw.x" = 1`` and ``[grid.fw] x = 1`` all answer ``fw.x``."""

    def __init__(self, text: str) -> None:
        self._lines: dict[str, int] = {}
        seen: dict[str, int] = {}
        here = ""
        for n, raw in enumerate(text.split("\n"), 1):  # TOML's lines: not splitlines' U+2028
            m = _HEADER.match(raw)
            if m:
                parts = _key_parts(m.group(2))
                here = self._table(parts, seen)
                if m.group(1) == "[[":
                    base = ".".join(parts)
                    seen[base] = seen.get(base, -1) + 1
                    here = self._table(parts, seen)
                self._add(here, n)
                continue
            k = _KEY.match(raw)
            if k:
                full = ".".join(p for p in (here, ".".join(_key_parts(k.group(1)))) if p)
                self._add(full, n)

    def _add(self, path: str, n: int) -> None:
        while path:  # and each enclosing path it is the first mention of: `[search.x]`, `search`
            self._lines.setdefault(path, n)
            path = _up(path)

    @staticmethod
    def _table(parts: list[str], seen: dict[str, int]) -> str:
        out: list[str] = []
        for i, p in enumerate(parts):
            base = ".".join(parts[: i + 1])
            out.append(f"{p}[{seen[base]}]" if base in seen else p)
        return ".".join(out)

    def line(self, path: str) -> int:
        """The line of ``path`` or of the nearest enclosing key or header; 0 if none."""
        while path:
            if path in self._lines:
                return self._lines[path]
            path = _up(path)
        return 0


@dataclass(frozen=True)
class Dist:
    """A random axis: ``kind`` uniform, log_uniform or integer on [low, high], or ``choices``."""

    kind: str
    low: float = 0.0
    high: float = 0.0
    choices: tuple[Any, ...] = ()


@dataclass(frozen=True)
class Block:
    """A ``[[grid]]`` (every combination of ``values``) or ``[[random]]`` (``draws`` draws of
    ``dists`` with ``seed``, the ``values`` as fixed or one-of lists)."""

    kind: str
    index: int
    values: dict[str, list[Any]]
    dists: dict[str, Dist] = field(default_factory=dict)
    draws: int = 0
    seed: int = 0
    label: str = ""


@dataclass(frozen=True)
class SweepSpec:
    path: str
    name: str
    scenario: str
    seeds: tuple[int, ...]
    fixed: dict[str, Any]
    blocks: tuple[Block, ...]
    out: str | None = None


MAX_DEPTH = 32  # nested tables and arrays (a spec needs 4); deeper would recurse in flatten, repr
_DEEP = f"nested deeper than {MAX_DEPTH} tables or arrays"


def _too_deep(data: dict[str, Any]) -> str | None:
    """The key path to a value nested deeper than `MAX_DEPTH`, or None."""
    todo: list[tuple[Any, str, int]] = [(data, "", 0)]
    while todo:
        v, path, depth = todo.pop()
        if depth > MAX_DEPTH:
            return path
        if isinstance(v, dict):
            todo += [(x, f"{path}.{k}" if path else k, depth + 1) for k, x in v.items()]
        elif isinstance(v, list):
            todo += [(x, path, depth + 1) for x in v]
    return None


def _lines(text: str) -> int:
    return text.count("\n") + (not text.endswith("\n"))


def _deepest_line(text: str) -> int:
    """The line where brackets and braces are nested deepest (strings not told apart)."""
    depth, deepest, line = 0, -1, 0
    for n, raw in enumerate(text.split("\n"), 1):
        for c in raw:
            depth += (c in "[{") - (c in "]}")
            if depth > deepest:
                deepest, line = depth, n
    return line


class SpecReader:
    """The TOML of one spec file and the line of each key, for the errors."""

    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.lines = KeyLines(text)
        try:
            self.data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            m = re.search(r"line (\d+)", str(e))
            line = int(m.group(1)) if m else (_lines(text) if "end of" in str(e) else 0)
            raise SpecError(path, line, f"not valid TOML: {e}") from None
        except RecursionError:  # tomllib recurses per nested array or inline table
            raise SpecError(path, _deepest_line(text), _DEEP) from None
        except ValueError as e:  # int() past Python's 4300 digits, not a TOMLDecodeError
            m = re.search(r"[0-9_]{4300}", text)
            line = text.count("\n", 0, m.start()) + 1 if m else 1
            raise SpecError(path, line, f"not valid TOML: {e}") from None
        deep = _too_deep(self.data)
        if deep is not None:
            raise self.error(deep, _DEEP)

    def error(self, where: str, reason: str) -> SpecError:
        return SpecError(self.path, self.lines.line(where), reason)

    def only(self, table: dict[str, Any], where: str, allowed: tuple[str, ...]) -> None:
        for k in table:
            if k not in allowed:
                pre = f"{where}." if where else ""
                raise self.error(pre + k, f"unknown key {k!r}; allowed: {', '.join(allowed)}")

    def scenario(self, value: Any, where: str) -> str:
        if value not in CLOSED_LOOP:
            raise self.error(where, f"unknown scenario {value!r}; closed-loop scenarios: "
                             + ", ".join(CLOSED_LOOP))  # fmt: skip
        return str(value)

    def seeds(self, value: Any, where: str = "seeds") -> tuple[int, ...]:
        if isinstance(value, int) and not isinstance(value, bool):
            if not 1 <= value <= MAX_RUNS:
                raise self.error(where, f"seeds = N needs N >= 1 and <= {MAX_RUNS}, got {value}")
            return tuple(range(value))
        ints = isinstance(value, list) and value
        if ints and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value):
            if len(set(value)) != len(value):
                raise self.error(where, "seeds has repeats")
            return tuple(value)
        raise self.error(where, f"seeds needs a count N >= 1 or a non-empty list of seeds >= 0, "
                         f"got {value!r}")  # fmt: skip

    def value(self, name: str, v: Any, where: str, scenarios: tuple[str, ...]) -> Any:
        parent, _, last = name.rpartition(".")
        if parent in AXES and last in COMPONENTS and component(name) is None:
            raise self.error(where, f"{parent} is one number: it has no .{last} component")
        if parent in AXES and component(name) is None:  # kp = {normal = …}: not a table axis
            raise self.error(where, f"{parent}: a random axis is one of {{{' | '.join(DISTS)} = "
                             f"[low, high]}}, got {last} = {v!r}")  # fmt: skip
        try:
            ax = axis(name)
            for s in scenarios:
                check_applies(ax, s)
            return canonical(ax, v)
        except (KeyError, ValueError) as e:
            raise self.error(where, f"{name}: {e.args[0]}") from None

    def dist(self, name: str, table: dict[str, Any], where: str, scen: tuple[str, ...]) -> Dist:
        if len(table) != 1 or next(iter(table)) not in DISTS:
            raise self.error(where, f"{name}: a random axis is one of {{{' | '.join(DISTS)} = "
                             f"[low, high]}}, got {table!r}")  # fmt: skip
        kind, rng = next(iter(table.items()))
        if (
            not isinstance(rng, list)
            or len(rng) != 2
            or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in rng)
        ):
            raise self.error(where, f"{name}: {kind} needs [low, high], got {rng!r}")  # fmt: skip
        lo, hi = rng
        if not lo < hi or (kind == "log_uniform" and lo <= 0):
            need = "0 < low < high" if kind == "log_uniform" else "low < high"
            raise self.error(where, f"{name}: {kind} needs {need}, got [{lo}, {hi}]")
        if kind == "integer" and not (isinstance(lo, int) and isinstance(hi, int)):
            raise self.error(where, f"{name}: integer needs whole bounds, got [{lo}, {hi}]")
        if kind == "integer" and max(-lo, hi) > 2**53:  # Dist holds floats; numpy draws int64
            raise self.error(where, f"{name}: integer needs bounds within ±2**53, got [{lo}, {hi}]")
        if not _finite_span(lo, hi):  # numpy's uniform draws need a finite high - low
            raise self.error(where, f"{name}: {kind} needs finite bounds and a finite high - low, "
                             f"got [{lo}, {hi}]")  # fmt: skip
        self.value(name, hi if kind == "integer" else float(hi), where, scen)  # the axis' type
        return Dist(kind, float(lo), float(hi))

    def fixed(self, table: Any, where: str, scenarios: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(table, dict):
            raise self.error(where, f"[{where}] must be a table")
        return {k: self.value(k, v, f"{where}.{k}", scenarios) for k, v in flatten(table).items()}


def _finite_span(lo: float, hi: float) -> bool:
    try:
        return math.isfinite(float(hi) - float(lo))
    except OverflowError:  # an integer past float's range (tomllib's are unbounded)
        return False


def flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested tables to dotted names; a distribution table ({uniform = …}) and an empty table
    stay values (refused as such, not dropped)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and v and not set(v) <= set(DISTS):
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _block_scenarios(r: SpecReader, values: Any, default: str, where: str) -> list[str]:
    if values is None:
        return [default]
    vals = values if isinstance(values, list) else [values]
    if not vals:
        raise r.error(where, "scenario: an empty list gives no runs")
    return [r.scenario(v, where) for v in vals]


def _block(r: SpecReader, kind: str, i: int, table: Any, default: str, where: str) -> Block:
    if not isinstance(table, dict):
        raise r.error(kind, f"{kind} must be a table ([[{kind}]])")
    table = dict(table)
    if kind == "grid" and ("draws" in table or "seed" in table):
        key = "draws" if "draws" in table else "seed"
        raise r.error(f"{where}.{key}", "draws/seed belong in a [[random]] block")
    label = table.pop("label", "")
    draws, seed = table.pop("draws", None), table.pop("seed", 0)
    scen = _block_scenarios(r, table.pop("scenario", None), default, f"{where}.scenario")
    values: dict[str, list[Any]] = {"scenario": scen} if len(scen) > 1 else {}
    dists: dict[str, Dist] = {}
    for name, v in flatten(table).items():
        at = f"{where}.{name}"
        if isinstance(v, dict):
            if kind == "grid":
                raise r.error(at, f"{name}: a grid axis is a list of values, not a table")
            dists[name] = r.dist(name, v, at, tuple(scen))
        elif isinstance(v, list):
            if not v:
                raise r.error(at, f"{name}: an empty list gives no runs (empty grid)")
            values[name] = [r.value(name, x, at, tuple(scen)) for x in v]
        else:
            values[name] = [r.value(name, v, at, tuple(scen))]
    if len(scen) == 1:
        values["scenario"] = scen
    if kind == "random":
        if not isinstance(draws, int) or isinstance(draws, bool) or draws < 1:
            raise r.error(f"{where}.draws" if draws is not None else where,
                          f"a [[random]] block needs draws = N >= 1, got {draws!r}")  # fmt: skip
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise r.error(f"{where}.seed", f"seed needs a whole number, got {seed!r}")
        return Block(kind, i, values, dists, draws, seed, str(label))
    return Block(kind, i, values, label=str(label))


TOP = ("name", "scenario", "seeds", "out", "fixed", "grid", "random")


def parse_spec(text: str, path: str = "<spec>") -> SweepSpec:
    """The checked spec; `SpecError` (line, reason) for anything wrong in it."""
    r = SpecReader(text, path)
    d = r.data
    r.only(d, "", TOP)
    if "scenario" not in d:
        raise SpecError(path, 1, "the spec needs scenario = NAME (the default of every block)")
    scenario = r.scenario(d["scenario"], "scenario")
    if "seeds" not in d:
        raise SpecError(path, 1, "the spec needs seeds = N or seeds = [..]")
    seeds = r.seeds(d["seeds"])
    fixed = r.fixed(d.get("fixed", {}), "fixed", (scenario,))
    if "scenario" in fixed:
        raise r.error("fixed.scenario", "set the scenario at the top, not in [fixed]")
    blocks: list[Block] = []
    sizes: list[tuple[int, str]] = []  # each block's points, for the cap on runs
    for kind in ("grid", "random"):
        raw = d.get(kind, [])
        for i, table in enumerate(raw if isinstance(raw, list) else [raw]):
            where = f"{kind}[{i}]" if isinstance(raw, list) else kind  # [[grid]] or one [grid]
            b = _block(r, kind, i, table, scenario, where)
            blocks.append(b)
            sizes.append((b.draws or math.prod(len(v) for v in b.values.values()), where))
    runs = (sum(n for n, _ in sizes) if sizes else 1) * len(seeds)
    if runs > MAX_RUNS:
        raise r.error(max(sizes)[1] if sizes else "seeds",
                      f"{runs} runs (points × {len(seeds)} seeds); a spec plans at most "
                      f"{MAX_RUNS}")  # fmt: skip
    for b in blocks:
        scen = tuple(b.values["scenario"])
        for name in fixed:
            r.value(name, fixed[name], f"fixed.{name}", scen)  # applies to the block's scenarios
    out = d.get("out")
    if out is not None and not isinstance(out, str):
        raise r.error("out", f"out needs a path, got {out!r}")
    name = d.get("name", "")
    if not isinstance(name, str):
        raise r.error("name", f"name needs a string, got {name!r}")
    return SweepSpec(path, name, scenario, seeds, fixed, tuple(blocks), out)
