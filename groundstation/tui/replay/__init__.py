"""The replay half of the TUI: play, pause, speed and seek over a `ReplayClient`."""

from groundstation.tui.replay.actions import REPLAY_REFUSAL, ReplayActions, live_only_refusal
from groundstation.tui.replay.controls import ReplayControls, upcoming

__all__ = ["REPLAY_REFUSAL", "ReplayActions", "ReplayControls", "live_only_refusal", "upcoming"]
