"""Replay of MCAP logs in the TUI, and the station's estimate against the emulator's truth.

`ReplayClient` is a `bus.RuntimeClient` whose snapshots come from logs on one clock
(`merged_messages`, `Timeline`); `fold` turns logged messages into the TUI's views;
`vehicle_series` gathers what a log holds of each vehicle's motion, and `truth_tracks` and
`truth_check` measure error and lag of the estimate (pure, in `truth`).
"""

from groundstation.replay.client import (
    SPEED_MAX,
    SPEED_MIN,
    ReplayClient,
    Timeline,
    merged_messages,
)
from groundstation.replay.tracks import VehicleSeries, truth_check, truth_tracks, vehicle_series
from groundstation.replay.truth import Series, Tracks, clock_offset, error_at, fit_lag

__all__ = [
    "SPEED_MAX",
    "SPEED_MIN",
    "ReplayClient",
    "Series",
    "Timeline",
    "Tracks",
    "VehicleSeries",
    "clock_offset",
    "error_at",
    "fit_lag",
    "merged_messages",
    "truth_check",
    "truth_tracks",
    "vehicle_series",
]
