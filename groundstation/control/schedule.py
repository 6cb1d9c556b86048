"""Gain schedules as data (thesis 3.3.3): stages of PD gains that switch on named conditions.

The thesis tuned its interception and joint controllers adaptively: low gains at the chaser's
launch and after the target changes direction, raised once flight is steady (about t = 20 s in
its fig 3.11); moderate joint-controller gains right after coupling, aggressive once stabilised.
Here a `GainSchedule` is a tuple of `Stage`s; a stage is left for the next when its `Advance`
condition holds (time in the stage, and/or the tracking error below a threshold for a while),
and named events (e.g. ``"target_maneuver"``) send the schedule back to a named stage. The
`Scheduler` is the only state, and every switch returns a message for the event log.
Pure: time is an argument.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from groundstation.control.errors import ControlError
from groundstation.control.pd import PDGains


@dataclass(frozen=True)
class Advance:
    """When to leave a stage: all given conditions must hold."""

    after_s: float = 0.0  # at least this long in the stage [s]
    error_below_m: float = math.inf  # tracking error norm below this [m] ...
    hold_s: float = 0.0  # ... continuously for this long [s]

    def describe(self) -> str:
        parts = [f"{self.after_s:g} s in stage"] if self.after_s > 0.0 else []
        if math.isfinite(self.error_below_m):
            parts.append(f"error < {self.error_below_m:g} m for {self.hold_s:g} s")
        return " and ".join(parts) or "at once"


@dataclass(frozen=True)
class Stage:
    name: str
    gains: PDGains
    advance: Advance | None = None  # None: the last stage, kept until an event restarts
    trim_ki: tuple[float, float, float] | None = None  # integral trim gains here; None: default


@dataclass(frozen=True)
class GainSchedule:
    """Stages in order, and which events send the schedule back to which stage."""

    name: str
    stages: tuple[Stage, ...]
    restart_on: tuple[tuple[str, str], ...] = ()  # (event name, stage name)

    def __post_init__(self) -> None:
        if not self.stages:
            raise ControlError(f"schedule {self.name!r} needs at least one stage")
        names = [s.name for s in self.stages]
        for ev, st in self.restart_on:
            if st not in names:
                raise ControlError(f"schedule {self.name!r}: event {ev!r} names no stage {st!r}")

    @classmethod
    def fixed(cls, name: str, gains: PDGains) -> GainSchedule:
        """One stage, never switching (the "schedule off" case)."""
        return cls(name, (Stage("fixed", gains),))

    def index(self, stage: str) -> int:
        return [s.name for s in self.stages].index(stage)


class Scheduler:
    """Where a `GainSchedule` is now. ``update`` and ``notify`` return switch messages."""

    def __init__(self, schedule: GainSchedule, t: float) -> None:
        self.schedule = schedule
        self.i = 0
        self.t_entered = t
        self._t_ok: float | None = None

    @property
    def stage(self) -> Stage:
        return self.schedule.stages[self.i]

    @property
    def gains(self) -> PDGains:
        return self.stage.gains

    def _go(self, t: float, i: int, why: str) -> str:
        old = self.stage.name
        self.i = i
        self.t_entered = t
        self._t_ok = None
        return f"gain schedule {self.schedule.name}: {old} -> {self.stage.name} ({why})"

    def update(self, t: float, error_m: float) -> list[str]:
        """Advance if the current stage's condition holds at time ``t`` [s]."""
        adv = self.stage.advance
        if adv is None or self.i + 1 >= len(self.schedule.stages):
            return []
        if error_m < adv.error_below_m:
            if self._t_ok is None:
                self._t_ok = t
        else:
            self._t_ok = None
        held = self._t_ok is not None and t - self._t_ok >= adv.hold_s - 1e-9
        if t - self.t_entered >= adv.after_s - 1e-9 and (
            held or not math.isfinite(adv.error_below_m)
        ):
            return [self._go(t, self.i + 1, adv.describe())]
        return []

    def retune(self, gains: PDGains) -> str:
        """Replace the current stage's gains (the operator's live edit); it stays the stage."""
        stages = list(self.schedule.stages)
        stages[self.i] = replace(stages[self.i], gains=gains)
        self.schedule = replace(self.schedule, stages=tuple(stages))
        return (
            f"gain schedule {self.schedule.name}: stage {self.stage.name} retuned "
            f"(kp {gains.kp}, kd {gains.kd})"
        )

    def notify(self, t: float, event: str) -> list[str]:
        """A named event; restarts the schedule at the stage it names, if any."""
        for ev, stage in self.schedule.restart_on:
            if ev == event:
                return [self._go(t, self.schedule.index(stage), event)]
        return []
