"""The faults a run is given (`--fault`), as data, and what they mean at a time. Pure.

A `FaultPlan` holds `Fault`s, each of one `kind` on one vehicle (`target`) or all (None):

- ``loss`` (`value`: the probability an RF packet is lost, both directions), ``ber`` (`value`:
  the probability a delivered bit flips), ``latency`` (`value` ± `jitter_s`: the link's latency
  after the air time, uniform in [value - jitter, value + jitter] s) replace the link preset's
  values for the whole run;
- ``outage`` (no link either way) and ``mocap-dropout`` (the vehicle's body not seen by motion
  capture) happen in a `Window` (from `start_s`, for `duration_s`) or at random
  (`RandomWindows`: a mean interval between starts and a mean duration, both exponential,
  drawn from the run's seed and the fault's place in the plan by `windows`: a random fault on
  all vehicles cuts them at the same instants, as a ground radio they share would; one fault
  per vehicle gives each radio its own, independent windows);
- ``restart`` (the emulator process restarts at `Window.start_s`; the emulator's only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

LINK_KINDS = ("loss", "ber", "latency")
WINDOW_KINDS = ("outage", "mocap-dropout")
KINDS = (*LINK_KINDS, *WINDOW_KINDS, "restart")


@dataclass(frozen=True)
class Window:
    """From `start_s` for `duration_s` [s] of the run's time."""

    start_s: float
    duration_s: float = 0.0

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s


@dataclass(frozen=True)
class RandomWindows:
    """Windows at random: exponential gaps (mean `mean_interval_s`) and durations (mean
    `mean_duration_s`), from t = 0."""

    mean_interval_s: float
    mean_duration_s: float


@dataclass(frozen=True)
class Fault:
    kind: str  # one of KINDS
    target: str | None = None  # a vehicle's name; None: every vehicle
    value: float = 0.0  # loss, ber: probability; latency: [s]
    jitter_s: float = 0.0  # latency only: ± [s]
    when: Window | RandomWindows | None = None  # outage, mocap-dropout, restart
    text: str = ""  # the spec as given (`--fault TEXT`)

    def applies_to(self, vehicle: str) -> bool:
        return self.target is None or self.target == vehicle

    def describe(self) -> str:
        """Short, for the TUI's link panel and the logs ("outage 30+3 s")."""
        w = self.when
        if self.kind == "loss":
            return f"loss {self.value * 100:g}%"
        if self.kind == "ber":
            return f"ber {self.value:g}"
        if self.kind == "latency":
            return f"latency {self.value * 1e3:g}±{self.jitter_s * 1e3:g} ms"
        name = "mocap dropout" if self.kind == "mocap-dropout" else self.kind
        if isinstance(w, RandomWindows):
            return f"{name} ~every {w.mean_interval_s:g} s for ~{w.mean_duration_s:g} s"
        assert w is not None
        if self.kind == "restart":
            return f"restart at {w.start_s:g} s"
        return f"{name} {w.start_s:g}+{w.duration_s:g} s"


@dataclass(frozen=True)
class FaultPlan:
    faults: tuple[Fault, ...] = ()
    seed: int = 0  # random windows are drawn from this (and the fault's place in the plan)
    # [s] this process's time 0 in the run's time (a restarted emulator's clock starts again)
    offset_s: float = 0.0

    def __bool__(self) -> bool:
        return bool(self.faults)

    def of(self, kind: str, vehicle: str | None = None) -> list[Fault]:
        """The faults of `kind` (on `vehicle`, if given: its own and the all-vehicle ones)."""
        return [f for f in self.faults
                if f.kind == kind and (vehicle is None or f.applies_to(vehicle))]  # fmt: skip

    def link_value(self, kind: str, vehicle: str) -> Fault | None:
        """The loss/ber/latency fault in force on `vehicle` (its own wins over an `all`)."""
        mine = self.of(kind, vehicle)
        own = [f for f in mine if f.target == vehicle]
        pick = own or mine
        return pick[0] if pick else None

    def windows(self, kind: str, vehicle: str, horizon_s: float) -> list[tuple[float, float]]:
        """[start, end) of the `kind` windows on `vehicle` from this process's time 0 to
        `horizon_s` [s], in its time; overlapping ones merged, sorted."""
        spans: list[tuple[float, float]] = []
        end = self.offset_s + horizon_s
        for i, f in enumerate(self.faults):
            if f.kind != kind or not f.applies_to(vehicle):
                continue
            if isinstance(f.when, Window):
                spans.append((f.when.start_s, f.when.end_s))
            elif isinstance(f.when, RandomWindows):
                spans += random_windows(f.when, np.random.default_rng((self.seed, i)), end)
        out: list[tuple[float, float]] = []
        for a, b in sorted(spans):
            a, b = max(0.0, a - self.offset_s), b - self.offset_s
            if b <= 0.0:
                continue
            if out and a <= out[-1][1]:
                out[-1] = (out[-1][0], max(out[-1][1], b))
            else:
                out.append((a, b))
        return out

    def restarts(self) -> list[float]:
        """The restarts still to come, in this process's time [s]."""
        return sorted(f.when.start_s - self.offset_s for f in self.of("restart")
                      if isinstance(f.when, Window) and f.when.start_s > self.offset_s)  # fmt: skip

    def shifted(self, offset_s: float) -> FaultPlan:
        """The same plan for a process whose time 0 is `offset_s` into the run."""
        return replace(self, offset_s=offset_s)

    def lines(self, vehicles: list[str]) -> dict[str, list[str]]:
        """Per vehicle, the faults on it, described (`Fault.describe`)."""
        return {v: [f.describe() for f in self.faults if f.applies_to(v)] for v in vehicles}

    def metadata(self) -> dict[str, str]:
        """For a log's `quadlink` metadata record: the specs as given, and the seed."""
        return {"faults": " ".join(f.text for f in self.faults), "fault_seed": str(self.seed),
                "fault_offset_s": f"{self.offset_s:g}"}  # fmt: skip


def random_windows(
    w: RandomWindows, rng: np.random.Generator, horizon_s: float
) -> list[tuple[float, float]]:
    """Alternating exponential gaps and windows from t = 0 until `horizon_s` [s]."""
    out: list[tuple[float, float]] = []
    t = 0.0
    while True:
        t += float(rng.exponential(w.mean_interval_s))
        if t >= horizon_s or not math.isfinite(t):
            return out
        d = float(rng.exponential(w.mean_duration_s))
        out.append((t, t + d))
        t += d


@dataclass
class WindowClock:
    """Whether a time falls in one of sorted windows, for times that never decrease (O(1)
    amortised per call: the serve loop asks at 100 Hz)."""

    windows: list[tuple[float, float]] = field(default_factory=list)
    _i: int = 0

    def active(self, t: float) -> bool:
        w = self.windows
        while self._i < len(w) and w[self._i][1] <= t:
            self._i += 1
        return self._i < len(w) and w[self._i][0] <= t
