"""What the replay keys do (play/pause, speed, seek, next event), on a replay's controls.

`QuadlinkApp` owns a `ReplayActions` when its client is a replay (a `ReplayControls`) and its
`action_replay_*` key actions delegate to it; live-only keys refuse in a replay with
`live_only_refusal`.
"""

from __future__ import annotations

from collections.abc import Callable

from groundstation.tui.replay.controls import ReplayControls, clamp_speed

REPLAY_REFUSAL = "replay: logs cannot be commanded"

# the app's event log: (time or None, level, message)
LogEvent = Callable[[float | None, str, str], None]


def live_only_refusal(binding_id: str) -> str:
    """What the operator is told when a live-only key is pressed in a replay."""
    return f"REFUSED {binding_id}: {REPLAY_REFUSAL} (live only)"


class ReplayActions:
    """The replay keys' effects. Owns nothing: it is handed the replay's controls, the app's
    event log (`log_event`) and how to repaint the replay bar (`repaint`)."""

    def __init__(
        self, controls: ReplayControls, log_event: LogEvent, repaint: Callable[[], None]
    ) -> None:
        self.controls = controls
        self.log_event = log_event
        self.repaint = repaint

    def _did(self, what: str | None = None) -> None:
        """After a replay key: log what it did and repaint the bar at once; the panels follow
        at the next poll (not polled here: two polls at once could both remount the columns)."""
        if what is not None:
            self.log_event(None, "op", what)
        self.repaint()

    def toggle(self) -> None:
        """Play or pause."""
        rc = self.controls
        rc.toggle()
        self._did("replay " + ("playing" if rc.playing else "paused"))

    def speed(self, factor: float) -> None:
        """Multiply the replay speed by `factor` (within the replay's limits)."""
        rc = self.controls
        rc.set_speed(clamp_speed(rc.speed * factor))
        self._did(f"replay speed {rc.speed:g}×")

    def seek(self, dt: float) -> None:
        """Jump `dt` seconds forward (negative: back)."""
        rc = self.controls
        rc.seek(rc.t - rc.timeline.t0 + dt)
        self._did()

    def next_event(self) -> None:
        """Jump to the next event in the log, or say there is none."""
        if not self.controls.next_event():
            self.log_event(None, "info", "replay: no further event in the log")
        self._did()
