"""The top bar: the status line (`status_text` of what the app knows, with how long the
runtime has been silent) and, live only, the mouse's Update and KILL buttons."""

from __future__ import annotations

from collections.abc import Callable

from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Button, Static

from groundstation.bus import Snapshot
from groundstation.tui.status import status_text


class StatusBar(Static):
    """One line of fixed size: repainted when its text changes, never re-laid out. `heard`
    when a snapshot arrives; `started` is when the app began waiting for the runtime."""

    def __init__(
        self, clock: Callable[[], float], started: float, *, id: str | None = None
    ) -> None:
        super().__init__("", id=id)
        self.clock = clock  # wall clock: "how long since the runtime spoke" only
        self.started = started
        self.last_heard: float | None = None  # wall time of the last snapshot
        self.plain = ""

    def heard(self) -> None:
        self.last_heard = self.clock()

    def show(self, title: str, snap: Snapshot | None, client_error: str | None) -> None:
        now = self.clock()
        silent = None if self.last_heard is None else now - self.last_heard
        text = status_text(title, snap, silent, client_error, now - self.started)
        if text.plain != self.plain:
            self.plain = text.plain
            self.update(text, layout=False)


class TopBar(Horizontal):
    """`status` (`#status`), then the `#update` and `#kill` buttons, shown when `live` (a
    replay cannot fly anything). Their presses bubble up to the app."""

    def __init__(
        self, clock: Callable[[], float], started: float, *, live: bool, id: str | None = None
    ) -> None:
        super().__init__(id=id)
        self.status = StatusBar(clock, started, id="status")
        self.live = live

    def compose(self) -> ComposeResult:
        yield self.status
        # for the mouse only: never focusable, so Tab + Enter cannot press KILL by accident
        update = Button("Update set points  u", id="update", variant="primary", compact=True)
        kill = Button("KILL ALL  ctrl+k", id="kill", variant="error", compact=True)
        for button in (update, kill):
            button.can_focus = False
            button.display = self.live
            yield button
