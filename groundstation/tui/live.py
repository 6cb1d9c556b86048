"""What the live keys do to the vehicles: an action on the selected one, and the set points
staged in the columns (nudged, typed, applied).

`QuadlinkApp` owns a `LiveActions` and its `action_*` key actions delegate to it, as the
replay keys' do to `replay.ReplayActions`; in a replay these keys refuse before they get
here (`bindings.LIVE_ONLY`), and whatever still reaches `send` is refused there.
"""

from __future__ import annotations

from collections.abc import Callable

from textual.screen import Screen

from groundstation.bus import UiRequest, VehicleAction
from groundstation.tui.bindings import NUDGE_M, NUDGE_YAW_DEG
from groundstation.tui.replay.actions import LogEvent
from groundstation.tui.widgets.fleet import VehicleColumns


class LiveActions:
    """The live keys' effects. Owns nothing: it is handed the vehicles' columns, how to send
    a request (`send`) and the app's event log (`log_event`); the app says which vehicle is
    selected (None: none yet)."""

    def __init__(
        self, fleet: VehicleColumns, send: Callable[[UiRequest], None], log_event: LogEvent
    ) -> None:
        self.fleet = fleet
        self.send = send
        self.log_event = log_event

    def vehicle(self, selected: str | None, action: str) -> None:
        """`action` (arm, land, ...) for the selected vehicle."""
        if selected is None:
            self.log_event(None, "warning", f"{action}: no vehicle yet")
            return
        self.send(VehicleAction(selected, action))

    def update_setpoints(self) -> None:
        """Send every column's staged set point; refuse (in its column) one that is not valid."""
        sent = 0
        for col in self.fleet.columns():
            staged = col.entry.collect()
            if isinstance(staged, str):
                col.entry.refuse(staged)
                self.log_event(None, "warning", f"{col.vehicle}: set point not sent: {staged}")
            elif staged is not None:
                col.entry.sent(staged)
                self.send(staged)
                sent += 1
        if sent == 0 and self.fleet.columns():
            self.log_event(None, "info", "update set points: nothing new staged")

    def nudge(self, selected: str | None, axis: str, sign: int) -> None:
        """Move the selected vehicle's staged `axis` by one step (`NUDGE_M`, `NUDGE_YAW_DEG`)."""
        if selected is None:
            return
        step = NUDGE_YAW_DEG if axis == "yaw" else NUDGE_M
        self.fleet.column(selected).entry.nudge(axis, sign * step)

    def edit(self, selected: str | None, field: str, screen: Screen[object]) -> None:
        """Put the keyboard in the selected vehicle's `field`, its text selected."""
        if selected is not None:
            # at once, not `focus()` (deferred): the keys typed right after must find it focused,
            # its text selected so that they replace it (not only when the Focus event is
            # handled: not at all when the field had focus already or the focus came back
            # with the terminal's)
            inp = self.fleet.column(selected).entry.field(field)
            screen.set_focus(inp)
            inp.select_all()
