"""The replay keys of the app (play/pause, speed, seek, next event), as a mixin.

`QuadlinkApp` mixes this in; the actions act only when the app's client is a replay
(`self.replay`, a `ReplayControls`) and refuse live-only keys with a message.
"""

from __future__ import annotations

from groundstation.tui.replay.controls import ReplayControls, clamp_speed
from groundstation.tui.widgets.replay_bar import ReplayBar

REPLAY_REFUSAL = "replay: logs cannot be commanded"


class ReplayActions:
    """Needs `replay`, `replay_bar` and `log_event` from the app."""

    replay: ReplayControls | None
    replay_bar: ReplayBar | None

    def log_event(self, t: float | None, level: str, message: str) -> None:
        raise NotImplementedError

    def _replay_did(self, what: str | None = None) -> None:
        """After a replay key: log what it did and repaint the bar at once; the panels follow
        at the next poll (not polled here: two polls at once could both remount the columns)."""
        if what is not None:
            self.log_event(None, "op", what)
        if self.replay_bar is not None:
            self.replay_bar.refresh_from_client()

    def action_replay_toggle(self) -> None:
        if self.replay is not None:
            self.replay.toggle()
            self._replay_did("replay " + ("playing" if self.replay.playing else "paused"))

    def action_replay_speed(self, factor: float) -> None:
        if self.replay is not None:
            self.replay.set_speed(clamp_speed(self.replay.speed * factor))
            self._replay_did(f"replay speed {self.replay.speed:g}×")

    def action_replay_seek(self, dt: float) -> None:
        if self.replay is not None:
            rc = self.replay
            rc.seek(rc.t - rc.timeline.t0 + dt)
            self._replay_did()

    def action_replay_next_event(self) -> None:
        if self.replay is not None:
            if not self.replay.next_event():
                self.log_event(None, "info", "replay: no further event in the log")
            self._replay_did()

    def action_refuse_live(self, binding_id: str) -> None:
        self.log_event(None, "warning", f"REFUSED {binding_id}: {REPLAY_REFUSAL} (live only)")
