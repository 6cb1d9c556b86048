"""The replay half of the TUI: play, pause, speed and seek over a `ReplayClient`."""

from groundstation.tui.replay.actions import REPLAY_REFUSAL, ReplayActions
from groundstation.tui.replay.controls import ReplayControls, upcoming

__all__ = ["REPLAY_REFUSAL", "ReplayActions", "ReplayControls", "upcoming"]
