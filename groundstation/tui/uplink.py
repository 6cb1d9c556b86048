"""Requests up: what the operator asks for goes to the runtime and into the event log, once.

In a replay nothing is sent: every request but the closing `Shutdown` is refused, in the log,
whatever path it came by (key, button, palette, widget). A request the client cannot send is
logged as an error; the UI stays up.
"""

from __future__ import annotations

from collections.abc import Callable

from groundstation.bus import RuntimeClient, Shutdown, UiRequest
from groundstation.tui.messages import request_text
from groundstation.tui.replay.actions import REPLAY_REFUSAL, LogEvent


class Uplink:
    """Sends to `client` and logs at the runtime time `now()` (None before the first
    snapshot). `replay`: refuse instead of sending."""

    def __init__(
        self,
        client: RuntimeClient,
        log_event: LogEvent,
        now: Callable[[], float | None],
        *,
        replay: bool,
    ) -> None:
        self.client = client
        self.log_event = log_event
        self.now = now
        self.replay = replay
        self.shutdown_sent = False

    def send(self, request: UiRequest) -> None:
        t = self.now()
        if self.replay:  # never sent: say so here, whatever path it came by
            if not isinstance(request, Shutdown):
                self.log_event(t, "warning", f"REFUSED {request_text(request)}: {REPLAY_REFUSAL}")
            return
        try:
            self.client.send(request)
        except Exception as e:
            self.log_event(t, "error", f"could not send {request_text(request)}: {e!r}")
            return
        self.log_event(t, "op", request_text(request))

    def shutdown(self) -> None:
        """`Shutdown`, the first time only (quit, and again when the app closes)."""
        if not self.shutdown_sent:
            self.shutdown_sent = True
            self.send(Shutdown())
