"""The lockstep station's answer to a body motion capture stops seeing: the live station's
hold-then-land (`groundstation.station.dropout.DropoutPolicy`, its default times: hold after
0.2 s, land with the set points stopped after 0.3 s, resume when seen again), applied around
`Fleet.tick` as the runtime's core applies it. Pure: time is an argument."""

from __future__ import annotations

from groundstation.station.dropout import DropoutAction, DropoutPolicy
from groundstation.station.fleet import Fleet
from groundstation.station.types import StationMode


class MocapWatch:
    """When motion capture last saw each vehicle, and what the policy makes of that age."""

    def __init__(self, policy: DropoutPolicy | None = None) -> None:
        self.policy = policy or DropoutPolicy()
        self.last_seen: dict[str, float] = {}  # each body's newest frame [s]
        self.stale: set[str] = set()  # vehicles whose set points a dropout has stopped

    def seen(self, name: str, t: float) -> None:
        self.last_seen[name] = t

    def apply(self, t: float, fleet: Fleet, name: str, mode: StationMode) -> tuple[bool, list[str]]:
        """After this tick's `Fleet.tick`: hold or land ``name``'s station if its body has gone
        unseen; (whether its set point is sent, the events to log)."""
        seen = self.last_seen.get(name)
        age = None if seen is None else t - seen
        drop = self.policy.step(name, mode, age)
        events = []
        if drop.action is DropoutAction.HOLD:
            fleet.stations[name].hold()
            events.append(f"{name}: motion capture lost for {age:.2f} s: holding")
        elif drop.action is DropoutAction.LAND:
            fleet.land(name)
            events.append(
                f"{name}: motion capture lost in {mode.value}: landing; set points stopped"
            )
        if drop.stale and name not in self.stale:
            self.stale.add(name)
        elif not drop.stale and name in self.stale:
            self.stale.discard(name)
            events.append(f"{name}: motion capture back, set points resumed")
        return not drop.stale, events
