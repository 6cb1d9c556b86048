"""`--fault` specs → `FaultPlan`. Pure; `FaultSpecError` says where a spec is wrong and why.

    KIND[=VALUE][@WHEN][:VEHICLE]        (VEHICLE: a vehicle's name or `all`, the default)

    loss=5%  loss=0.05                   RF packets lost, both directions (replaces the preset's)
    ber=1e-4                             bit error rate of delivered bytes
    latency=20ms±5ms  latency=20ms+-5ms  latency after the air time, uniform in 15…25 ms
    outage@30s+3s                        no link either way from 30 s for 3 s
    outage@~60s+2s                       outages at random: every ~60 s, ~2 s long (exponential)
    mocap-dropout@40s+2s:quad2           quad2's body unseen by motion capture from 40 s for 2 s
    restart@60s                          the emulator process restarts at 60 s (serve, --emulate)

Times are seconds of the run (the emulator's clock: 0 when it starts) unless given in ms or min.
Hand-written rather than a parser library: the grammar is four fields, and the errors need the
character position, which a regex per field gives directly.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence

from firmware_emu.faults.errors import FaultSpecError
from firmware_emu.faults.spec import KINDS, LINK_KINDS, Fault, FaultPlan, RandomWindows, Window

_KIND = re.compile(r"[a-z][a-z-]*")
_NUMBER = re.compile(r"(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_WORD = re.compile(r"[A-Za-z]+")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")
_UNIT_S = {"ms": 1e-3, "s": 1.0, "min": 60.0}


class _Cursor:
    def __init__(self, text: str) -> None:
        self.text = text
        self.pos = 0

    def fail(self, reason: str, at: int | None = None) -> FaultSpecError:
        return FaultSpecError(self.text, self.pos if at is None else at, reason)

    def take(self, pattern: re.Pattern[str]) -> str | None:
        m = pattern.match(self.text, self.pos)
        if m is None or not m.group():
            return None
        self.pos = m.end()
        return m.group()

    def literal(self, *options: str) -> str | None:
        for o in options:
            if self.text.startswith(o, self.pos):
                self.pos += len(o)
                return o
        return None

    def at_end(self) -> bool:
        return self.pos >= len(self.text)

    def number(self, what: str) -> float:
        start = self.pos
        text = self.take(_NUMBER)
        if text is None:
            raise self.fail(f"expected {what} (a number)", start)
        return float(text)

    def duration(self, what: str) -> float:
        v = self.number(what)
        start = self.pos
        word = self.take(_WORD)
        if word is not None and word not in _UNIT_S:
            raise self.fail(f"unknown unit {word!r}; times are in ms, s or min", start)
        return v * _UNIT_S[word or "s"]


def parse_fault(text: str) -> Fault:
    """One spec (module docstring)."""
    c = _Cursor(text.strip())
    kind = c.take(_KIND)
    if kind not in KINDS:
        raise c.fail(f"unknown fault kind {kind or c.text[:1]!r}; kinds: {', '.join(KINDS)}", 0)
    value, jitter, when = 0.0, 0.0, None
    if c.literal("="):
        if kind not in LINK_KINDS:
            raise c.fail(f"{kind} takes no =VALUE; it takes @WHEN (e.g. {kind}@30s+3s)", c.pos - 1)
        value, jitter = _value(c, kind)
    elif kind in LINK_KINDS:
        raise c.fail(f"{kind} needs =VALUE (e.g. {_EXAMPLE[kind]})")
    if c.literal("@"):
        if kind in LINK_KINDS:
            raise c.fail(f"{kind} holds for the whole run (a timed cut is outage@T+D)", c.pos - 1)
        when = _when(c, kind)
    elif kind not in LINK_KINDS:
        raise c.fail(f"{kind} needs @WHEN (e.g. {_EXAMPLE[kind]})")
    target = None
    if c.literal(":"):
        if kind == "restart":
            raise c.fail("restart restarts the whole emulator: no :VEHICLE", c.pos - 1)
        start = c.pos
        name = c.take(_NAME)
        if name is None:
            raise c.fail("expected a vehicle's name (or all) after ':'", start)
        target = None if name == "all" else name
    if not c.at_end():
        raise c.fail(f"unexpected {c.text[c.pos :]!r}; the parts are =VALUE, @WHEN, :VEHICLE")
    return Fault(kind, target, value, jitter, when, c.text)


_EXAMPLE = {"loss": "loss=5%", "ber": "ber=1e-4", "latency": "latency=20ms±5ms",
            "outage": "outage@30s+3s", "mocap-dropout": "mocap-dropout@40s+2s:quad2",
            "restart": "restart@60s"}  # fmt: skip


def _value(c: _Cursor, kind: str) -> tuple[float, float]:
    start = c.pos
    if kind == "latency":
        lat = c.duration("a latency, e.g. 20ms")
        jitter = 0.0
        if c.literal("±", "+-"):
            jitter = c.duration("a jitter, e.g. 5ms")
        if jitter > lat:
            raise c.fail(f"the jitter ({jitter * 1e3:g} ms) exceeds the latency", start)
        return lat, jitter
    v = c.number("a probability, e.g. 0.05 or 5%")
    if c.literal("%"):
        v /= 100.0
    if not 0.0 <= v <= 1.0:
        hint = f" (did you mean {v:g}%?)" if v <= 100 else ""
        raise c.fail(f"a probability is 0 to 1 (or 0% to 100%), got {v:g}{hint}", start)
    return v, 0.0


def _when(c: _Cursor, kind: str) -> Window | RandomWindows:
    if c.literal("~"):
        if kind == "restart":
            raise c.fail("restarts are at chosen times (restart@60s), not at random", c.pos - 1)
        start = c.pos
        every = c.duration("the mean interval, e.g. ~60s")
        if every <= 0:
            raise c.fail("the mean interval must be > 0", start)
        if not c.literal("+"):
            raise c.fail("expected +MEAN_DURATION, e.g. ~60s+2s")
        start = c.pos
        mean = c.duration("the mean duration, e.g. 2s")
        if mean <= 0:
            raise c.fail("the mean duration must be > 0", start)
        return RandomWindows(every, mean)
    at = c.duration("a time, e.g. 30s")
    if kind == "restart":
        if c.text.startswith("+", c.pos):
            raise c.fail("a restart takes no duration (the emulator restarts at once)")
        if at <= 0:
            raise c.fail("a restart must be after the start (> 0 s)")
        return Window(at)
    if not c.literal("+"):
        raise c.fail("expected +DURATION, e.g. @30s+3s (or @~60s+2s at random)")
    start = c.pos
    d = c.duration("a duration, e.g. 3s")
    if d <= 0 or not math.isfinite(d):
        raise c.fail("the duration must be > 0", start)
    return Window(at, d)


def parse_faults(
    texts: Sequence[str],
    vehicles: Sequence[str] | None = None,
    seed: int = 0,
    refuse: Mapping[str, str] | None = None,
) -> FaultPlan:
    """Every `--fault`; checked against the run's `vehicles` (if given), for link values given
    twice to the same vehicles, and against `refuse` (kind → why this command cannot do it)."""
    faults: list[Fault] = []
    for text in texts:
        f = parse_fault(text)
        if refuse and f.kind in refuse:
            raise FaultSpecError(f.text, 0, refuse[f.kind])
        if f.target is not None and vehicles is not None and f.target not in vehicles:
            raise FaultSpecError(f.text, f.text.rindex(":") + 1,
                                 f"no vehicle {f.target!r} here (vehicles: "
                                 f"{', '.join(vehicles)}, or all)")  # fmt: skip
        if f.kind in LINK_KINDS:
            for g in faults:
                if g.kind == f.kind and g.target == f.target:
                    who = f.target or "every vehicle"
                    raise FaultSpecError(f.text, 0, f"{f.kind} for {who} given twice "
                                         f"(first: {g.text!r})")  # fmt: skip
        faults.append(f)
    return FaultPlan(tuple(faults), seed)
