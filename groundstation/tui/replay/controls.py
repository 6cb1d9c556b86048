"""What the TUI needs of a replay: `ReplayControls`, a structural type `ReplayClient` satisfies.

The app checks `isinstance(client, ReplayControls)` (runtime checkable: the attributes and
methods exist) and, if so, shows the replay bar, binds the replay keys and refuses live-only
actions. Times on the bar are relative to the start of the log, like `Snapshot.t`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

from groundstation.replay.client import SPEED_MAX, SPEED_MIN


class TimelineView(Protocol):
    t0: float  # log time of the first message [s]
    t_end: float  # log time of the last message [s]
    events: Sequence[tuple[float, Any]]  # (log time, message with .data["message"])


@runtime_checkable
class ReplayControls(Protocol):
    t: float  # replay time, log time [s]
    speed: float
    playing: bool
    timeline: TimelineView

    def play(self, playing: bool = True) -> None: ...
    def toggle(self) -> None: ...
    def set_speed(self, speed: float) -> None: ...
    def seek(self, t_rel: float) -> None: ...
    def next_event(self) -> bool: ...


def upcoming(rc: ReplayControls) -> tuple[float, str] | None:
    """The next event after the replay time: (time since start of log, its message)."""
    for te, m in rc.timeline.events:
        if te > rc.t + 1e-9:
            data = getattr(m, "data", {}) or {}
            return te - rc.timeline.t0, str(data.get("message", "event"))
    return None


def clamp_speed(speed: float) -> float:
    return min(SPEED_MAX, max(SPEED_MIN, speed))
