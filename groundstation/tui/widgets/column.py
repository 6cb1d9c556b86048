"""One vehicle's column: status panel, set-point entry and plots, fed one `VehicleView`."""

from __future__ import annotations

import re

from textual import events
from textual.app import ComposeResult
from textual.containers import Vertical

from groundstation.bus import VehicleView
from groundstation.tui.messages import VehicleSelected
from groundstation.tui.widgets.plots import PositionPlots
from groundstation.tui.widgets.setpoint import SetpointEntry
from groundstation.tui.widgets.vehicle_panel import VehiclePanel


def column_id(vehicle: str) -> str:
    """A DOM id for `vehicle` (ids allow letters, digits, `-` and `_`)."""
    return "veh-" + re.sub(r"[^A-Za-z0-9_-]", "_", vehicle)


class VehicleColumn(Vertical):
    def __init__(self, vehicle: str) -> None:
        super().__init__(id=column_id(vehicle), classes="vehicle-column")
        self.vehicle = vehicle

    def compose(self) -> ComposeResult:
        yield VehiclePanel(self.vehicle, classes="panel")
        yield SetpointEntry(self.vehicle, classes="setpoint")
        yield PositionPlots(classes="plots")

    @property
    def panel(self) -> VehiclePanel:
        return self.query_one(VehiclePanel)

    @property
    def entry(self) -> SetpointEntry:
        return self.query_one(SetpointEntry)

    @property
    def plots(self) -> PositionPlots:
        return self.query_one(PositionPlots)

    def show(self, t: float, view: VehicleView) -> None:
        self.panel.view = view
        if view.station_mode == "idle" and view.position is not None:
            # nothing commanded: stage from where the vehicle is, so "z 1, u" is a climb in
            # place (in idle the runtime's set point is a default, often far from the vehicle)
            x, y, z = view.position
            self.entry.set_applied((x, y, max(z, 0.0)), view.yaw or 0.0)
        else:
            self.entry.set_applied(view.position_sp, view.yaw_sp)
        self.plots.push(t, view)

    def set_selected(self, selected: bool) -> None:
        self.panel.selected = selected
        self.set_class(selected, "-selected")

    def on_click(self, event: events.Click) -> None:
        self.post_message(VehicleSelected(self.vehicle))
