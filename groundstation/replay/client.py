"""Replay MCAP logs in the TUI: a `RuntimeClient` whose Snapshots come from logs, not links.

`Timeline` (pure) merges the messages of several files (the ground station's and the
emulator's) onto one time axis and folds them into per-vehicle state; `snapshot(t)` gives the
`Snapshot` the runtime would have shown at log time t. `ReplayClient` is the thin shell: a
replay clock (play/pause, speed 0.1×–50×, seek, jump to the next event) read from an injected
wall clock; `poll()` returns the Snapshot at the replay time and the events passed since the
last poll. UI requests are refused (a replay cannot fly anything), politely.

With an emulator log (truth) beside a station log (estimates), each vehicle's view also carries
a `TruthCheck`: the station's estimate against the truth and its lag (`replay_truth`). The
arrays are built once when the Timeline loads; a snapshot then costs O(window).

Split by concept: this file is the `Timeline`, the `ReplayClient` and `merged_messages` (the
logs read and put on one clock); folding one message into a vehicle's view fields, and those
fields into a `VehicleView`, is `replay_fold`; the logged truth and estimates gathered into
tracks and a snapshot's `TruthCheck` are `replay_tracks` (pure, like `replay_truth`).
`truth_tracks` and `truth_check` are importable from here.
"""

from __future__ import annotations

import bisect
import re
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from groundstation.bus import (
    EventRecord,
    RequestResult,
    RuntimeClient,
    Snapshot,
    TruthCheck,
    UiRequest,
)
from groundstation.mcaplog.clock import read_clock
from groundstation.mcaplog.reader import LoggedMessage, read_messages
from groundstation.mcaplog.topics import EVENTS_TOPIC
from groundstation.replay.fold import fold, vehicle_view
from groundstation.replay.tracks import truth_check, truth_tracks

SPEED_MIN, SPEED_MAX = 0.1, 50.0
_LEVELS = {0: "info", 1: "info", 2: "info", 3: "warning", 4: "error", 5: "error"}
# the lockstep emulator has no /station topic: the station's mode comes from its events
_MODE_EVENT = re.compile(r"^(\S+): mode (\S+) -> (\S+)")


def merged_messages(
    paths: Sequence[str | Path], topics: Callable[[Path], Sequence[str] | None] | None = None
) -> tuple[list[LoggedMessage], bool]:
    """The messages of several logs on one clock, and whether their clocks were aligned: each
    log that records its clock's origin (`mcaplog.clock`: the runtime's and `firmware-emu
    serve`'s do) is moved onto the first such log's clock; others (lockstep, older logs) are
    taken as they are. ``topics(path)``: which topics to read of each (None: all)."""
    msgs: list[LoggedMessage] = []
    origins = [read_clock(p) for p in paths]
    ref = next((o for o in origins if o is not None), None)
    for p, origin in zip(paths, origins, strict=True):
        shift = 0 if origin is None or ref is None else origin.shift_ns(ref)
        got: Iterable[LoggedMessage] = read_messages(p, None if topics is None else topics(Path(p)))
        if shift:
            got = [replace(m, log_time_ns=m.log_time_ns + shift) for m in got]
        msgs.extend(got)
    return msgs, sum(o is not None for o in origins) >= 2


class Timeline:
    """Messages of several logs merged by log time; state at any time by folding."""

    def __init__(
        self, messages: Iterable[LoggedMessage], name: str = "replay", clocks_aligned: bool = False
    ) -> None:
        self.messages = sorted(messages, key=lambda m: m.log_time_ns)
        self.times = [m.log_time_ns / 1e9 for m in self.messages]
        self.name = name
        self.t0 = self.times[0] if self.times else 0.0
        self.t_end = self.times[-1] if self.times else 0.0
        self.events = [(m.log_time_ns / 1e9, m) for m in self.messages if m.topic == EVENTS_TOPIC]
        self.vehicles = sorted(
            {m.topic.split("/")[1] for m in self.messages if m.topic.count("/") >= 2}
            - {"runtime", "scenario"}
        )
        self._cache: tuple[int, dict[str, dict[str, Any]]] = (0, {})
        # estimate vs truth, if both (the clocks' offset estimated unless the logs gave it)
        self.tracks = truth_tracks(self.messages, self.vehicles, not clocks_aligned)
        self._checks: tuple[float, dict[str, TruthCheck]] = (float("nan"), {})

    @classmethod
    def from_files(cls, paths: Sequence[str | Path]) -> Timeline:
        """The logs merged on one clock (`merged_messages`)."""
        msgs, aligned = merged_messages(paths)
        return cls(msgs, ", ".join(Path(p).name for p in paths), clocks_aligned=aligned)

    def _state(self, t: float) -> dict[str, dict[str, Any]]:
        k = bisect.bisect_right(self.times, t)
        start, cached = self._cache
        if k < start:  # went back: fold from the beginning
            start, cached = 0, {}
        state = {n: dict(v) for n, v in cached.items()}
        for m in self.messages[start:k]:
            if m.topic == EVENTS_TOPIC:
                mode = _MODE_EVENT.match(str(m.data.get("message", "")))
                if mode and mode.group(1) in self.vehicles:
                    state.setdefault(mode.group(1), {})["station_mode"] = mode.group(3)
                continue
            parts = m.topic.split("/", 2)
            if len(parts) == 3 and parts[1] in self.vehicles:
                v = state.setdefault(parts[1], {})
                if parts[2] == "truth/state":
                    v["truth"] = True
                v["_t"] = m.log_time_ns / 1e9
                fold(v, parts[2], m.data)
        self._cache = (k, state)
        return state

    def truth_checks(self, t: float) -> dict[str, TruthCheck]:
        """Each vehicle's TruthCheck at log time t (the last answer kept: a paused replay)."""
        t_done, checks = self._checks
        if t != t_done:
            checks = {n: truth_check(tr, t) for n, tr in self.tracks.items()}
            self._checks = (t, checks)
        return checks

    def snapshot(self, t: float) -> Snapshot:
        state = self._state(t)
        checks = self.truth_checks(t)
        views = tuple(vehicle_view(n, state.get(n, {}), t, checks.get(n)) for n in self.vehicles)
        return Snapshot(t=t - self.t0, vehicles=views, hl_rate_hz=20.0, log_path=self.name)

    def events_between(self, t_a: float, t_b: float) -> list[EventRecord]:
        out = []
        for te, m in self.events:
            if t_a < te <= t_b:
                level = _LEVELS.get(int(m.data.get("level", 2)), "info")
                out.append(EventRecord(te - self.t0, level, str(m.data.get("message", ""))))
        return out

    def next_event(self, t: float) -> float | None:
        return next((te for te, _ in self.events if te > t + 1e-9), None)


class ReplayClient(RuntimeClient):
    """The TUI's handle on a replay: a replay clock over a `Timeline`."""

    def __init__(self, timeline: Timeline, clock: Callable[[], float] = time.monotonic) -> None:
        self.timeline = timeline
        self._clock = clock
        self.t = timeline.t0  # replay time (log time) [s]
        self.speed = 1.0
        self.playing = True
        self._wall = clock()
        self._emitted_t = timeline.t0 - 1e-9
        self._replies: list[RequestResult] = []

    def _advance(self) -> None:
        now = self._clock()
        if self.playing:
            self.t = min(self.timeline.t_end, self.t + (now - self._wall) * self.speed)
        self._wall = now

    def play(self, playing: bool = True) -> None:
        self._advance()
        self.playing = playing

    def toggle(self) -> None:
        self.play(not self.playing)

    def set_speed(self, speed: float) -> None:
        self._advance()
        self.speed = min(SPEED_MAX, max(SPEED_MIN, speed))

    def seek(self, t_rel: float) -> None:
        """Jump to `t_rel` seconds after the start of the log."""
        self._advance()
        self.t = min(self.timeline.t_end, max(self.timeline.t0, self.timeline.t0 + t_rel))
        self._emitted_t = self.t

    def next_event(self) -> bool:
        te = self.timeline.next_event(self.t)
        if te is None:
            return False
        self._advance()
        self._emitted_t = te - 1e-9  # emit that event
        self.t = te
        return True

    def send(self, request: UiRequest) -> None:
        self._replies.append(RequestResult(request, False, "replay: logs cannot be commanded"))

    def poll(self) -> list[Snapshot | EventRecord | RequestResult]:
        self._advance()
        items: list[Snapshot | EventRecord | RequestResult] = []
        items.extend(self.timeline.events_between(self._emitted_t, self.t))
        self._emitted_t = max(self._emitted_t, self.t)
        items.extend(self._replies)
        self._replies.clear()
        items.append(self.timeline.snapshot(self.t))
        return items

    def close(self) -> None:
        pass
