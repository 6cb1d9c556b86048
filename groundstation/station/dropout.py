"""What the station does when motion capture of a flying vehicle stops, pure: hold, then land.

A body the tracker stops seeing (occluded, out of the volume, the tracker or its feed down)
sends no more frames; the age of its newest frame grows. `DropoutPolicy.step(name, mode, age)`
is called every tick with the station's mode and that age and says, per vehicle:

- age ≤ `hold_after_s` (0.2 s, four ticks at 20 Hz): `FRESH`, nothing to do;
- then `HOLDING`: a station in goto or intercept switches to hold where its estimate is (the
  α-β filter coasts on its last velocity) and keeps sending set points, so a short occlusion
  neither drops the vehicle into its failsafe nor flies it on toward a stale target;
- after `land_after_s` (the runtime's `mocap_timeout_s`, 0.3 s): `LOST`: the station lands
  (a coupled stack: the joint landing) and its set points stop, so the vehicle's own link-loss
  failsafe (level and descend, then motors off) brings it down; if the body is seen again the
  landing goes on under control, from motion capture.

An idle station never drops out. Actions are returned once, on the transition (`HOLD`,
`LAND`); `stage(name)` is where each vehicle is.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from groundstation.station.types import StationMode

HOLDABLE = (StationMode.GOTO, StationMode.INTERCEPT)  # modes a dropout switches to hold


class DropoutStage(enum.Enum):
    FRESH = "fresh"
    HOLDING = "holding"
    LOST = "lost"


class DropoutAction(enum.Enum):
    NONE = "none"
    HOLD = "hold"  # switch the station to hold at its estimate
    LAND = "land"  # land (and stop the set points: `stale`)


@dataclass(frozen=True)
class DropoutStep:
    stage: DropoutStage
    action: DropoutAction

    @property
    def stale(self) -> bool:
        """Whether the set points stop (the vehicle's failsafe takes over)."""
        return self.stage is DropoutStage.LOST


@dataclass
class DropoutPolicy:
    """Hold, then land (module docstring). Owns each vehicle's stage."""

    hold_after_s: float = 0.2
    land_after_s: float = 0.3
    stages: dict[str, DropoutStage] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 0.0 <= self.hold_after_s <= self.land_after_s:
            raise ValueError(
                f"need 0 <= hold_after_s <= land_after_s, got {self.hold_after_s}, "
                f"{self.land_after_s}"
            )

    def stage(self, name: str) -> DropoutStage:
        return self.stages.get(name, DropoutStage.FRESH)

    def step(self, name: str, mode: StationMode, age: float | None) -> DropoutStep:
        """This tick's stage of `name` (in `mode`, newest frame `age` s old, None: never seen)
        and the action to take now."""
        prev = self.stage(name)
        if mode is StationMode.IDLE:
            now = DropoutStage.FRESH
        elif age is None or age > self.land_after_s:
            now = DropoutStage.LOST
        elif age > self.hold_after_s:
            now = DropoutStage.LOST if prev is DropoutStage.LOST else DropoutStage.HOLDING
        else:
            now = DropoutStage.FRESH
        self.stages[name] = now
        action = DropoutAction.NONE
        if now is DropoutStage.HOLDING and prev is DropoutStage.FRESH and mode in HOLDABLE:
            action = DropoutAction.HOLD
        elif (
            now is DropoutStage.LOST
            and prev is not DropoutStage.LOST
            and mode is not StationMode.LAND
        ):
            action = DropoutAction.LAND
        return DropoutStep(now, action)
