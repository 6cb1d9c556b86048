"""What the runtime core emits between two drains, pure: events for the operator, answers to
operator requests and log records (MCAP topic, time, payload), with the Foxglove scene records
(`mcaplog.scene.EstimateScene`: the estimate's frame, the body, the set point) they imply.

`StationCore` owns one `Journal` and hands it to the pieces it is built from (its operator
requests and its downlink), which write to it; the shell takes everything with `drain()`.
"""

from __future__ import annotations

from typing import Any

from groundstation.bus import EventRecord, RequestResult
from groundstation.mcaplog.payloads import log_message, log_time_ns
from groundstation.mcaplog.scene import EstimateScene
from groundstation.mcaplog.schemas.registry import LogLevel
from groundstation.mcaplog.topics import EVENTS_TOPIC
from groundstation.runtime.vehicle import LogRecord

_LEVELS = {"info": LogLevel.INFO, "warning": LogLevel.WARNING, "error": LogLevel.ERROR}


class Journal:
    """Owns the events, request results and log records not yet drained, in order."""

    def __init__(self) -> None:
        self.events: list[EventRecord] = []
        self.results: list[RequestResult] = []
        self.log: list[LogRecord] = []
        # Foxglove's 3D scene (estimate frame, body, set point) from the station's records
        self.scene = EstimateScene()

    def event(self, t: float, level: str, message: str, name: str = "station") -> None:
        """An event for the operator at `t`, also logged on the events topic."""
        self.events.append(EventRecord(t, level, message))
        payload = log_message(log_time_ns(t), message, _LEVELS.get(level, LogLevel.INFO), name)
        self.log.append(LogRecord(EVENTS_TOPIC, t, payload))

    def result(self, result: RequestResult) -> None:
        """The answer to an operator request."""
        self.results.append(result)

    def record(self, topic: str, t: float, payload: dict[str, Any]) -> None:
        """A log record on `topic` at `t` (and the scene records it implies)."""
        self.log.append(LogRecord(topic, t, payload))
        for extra in self.scene.records(topic, t, payload):
            self.log.append(LogRecord(*extra))

    def drain(self) -> tuple[list[EventRecord], list[RequestResult], list[LogRecord]]:
        """Everything emitted since the last drain; the journal is empty afterwards."""
        out = (self.events, self.results, self.log)
        self.events, self.results, self.log = [], [], []
        return out
