"""Messages that travel up the TUI's DOM (widgets → app). State travels down as reactives."""

from __future__ import annotations

import math

from textual.message import Message

from groundstation.bus import SetGains, SetTarget, StartScenario, UiRequest, VehicleAction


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


def request_text(request: UiRequest) -> str:
    """One line for the log: what the operator asked for, in UI units."""
    if isinstance(request, SetTarget):
        p = request.position
        return (
            f"set point {request.vehicle}: x {p[0]:.2f} y {p[1]:.2f} z {p[2]:.2f} m "
            f"yaw {math.degrees(request.yaw):.1f}°"
        )
    if isinstance(request, VehicleAction):
        who = "ALL" if request.vehicle == "*" else request.vehicle
        return f"{request.action.upper() if request.action == 'kill' else request.action} {who}"
    if isinstance(request, SetGains):
        return f"gains {request.vehicle}: kp {request.kp} kd {request.kd}"
    if isinstance(request, StartScenario):
        return f"start scenario {request.name}"
    return type(request).__name__.lower()
