"""What the runtime's items put in the UI besides the panels: the event log's lines (events,
request results, the client failing) and the gain-schedule lines the scenario panel shows.

`RuntimeFeed` reads the client for the app's poll; the app routes each item in order: the
newest snapshot to the panels, earlier ones to the plots only (`latest_snapshot`), events and
results here.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence

from groundstation.bus import EventRecord, RequestResult, RuntimeClient, Snapshot
from groundstation.tui.messages import request_text

# the app's event log: (time or None, level, message)
LogEvent = Callable[[float | None, str, str], None]
SCHEDULE_PREFIX = "gain schedule "  # an event "gain schedule NAME: a -> b (why)"


def latest_snapshot(items: Sequence[object]) -> int:
    """The index of the last snapshot in one poll's items (-1: none)."""
    return max((i for i, item in enumerate(items) if isinstance(item, Snapshot)), default=-1)


def result_entry(result: RequestResult) -> tuple[str, str]:
    """The event log's level and line for the result of a request."""
    req, why = result.request, result.message
    if result.ok:
        return "info", f"ok: {request_text(req)}" + (f" ({why})" if why else "")
    return "warning", f"REFUSED {request_text(req)}: {why}"


def log_title(snap: Snapshot) -> str:
    """The event log's border title: where the runtime logs, if it does."""
    return f"events · log {snap.log_path}" if snap.log_path else "events"


class RuntimeFeed:
    """Polls `client` (a failure is logged once and kept in `error`; the UI stays up), logs
    events and results, and keeps the recent gain-schedule changes in `schedule_lines`."""

    def __init__(self, client: RuntimeClient, log_event: LogEvent) -> None:
        self.client = client
        self.log_event = log_event
        self.error: str | None = None
        self.schedule_lines: deque[str] = deque(maxlen=12)

    def poll(self) -> list[Snapshot | EventRecord | RequestResult]:
        try:
            return self.client.poll()
        except Exception as e:  # the runtime died: say so once, keep the UI up
            if self.error is None:
                self.error = f"runtime unreachable: {e!r}"
                self.log_event(None, "error", self.error)
            return []

    def event(self, event: EventRecord) -> None:
        self.log_event(event.t, event.level, event.message)
        if event.message.startswith(SCHEDULE_PREFIX):
            self.schedule_lines.append(
                f"{event.t:6.1f} s {event.message.removeprefix(SCHEDULE_PREFIX)}"
            )

    def result(self, result: RequestResult, t: float | None) -> None:
        self.log_event(t, *result_entry(result))
