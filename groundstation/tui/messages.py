"""Messages that travel up the TUI's DOM (widgets → app). State travels down as reactives."""

from __future__ import annotations

from textual.message import Message

from groundstation.bus import UiRequest


class Request(Message):
    """A widget wants `request` sent to the runtime; the app sends it and logs it."""

    def __init__(self, request: UiRequest) -> None:
        super().__init__()
        self.request = request


class VehicleSelected(Message):
    """The operator picked a vehicle (clicked its panel)."""

    def __init__(self, vehicle: str) -> None:
        super().__init__()
        self.vehicle = vehicle


class ApplyStaged(Message):
    """Apply every vehicle's staged set point (Enter in a set-point field, or the button)."""
