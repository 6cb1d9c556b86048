"""An in-process `RuntimeClient` that replays scripted items and records requests.

For widget tests and for looking at the UI without a runtime: `ScriptedClient(items)` hands out
the queued items on `poll()` (all of them, or `per_poll` at a time), and keeps every request the
UI sent in `requests`. `respond` decides the `RequestResult` each request gets (by default: ok).
`view(...)`/`snapshot(...)` build plausible `VehicleView`s and `Snapshot`s with overrides.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import Any

from groundstation.bus import (
    EventRecord,
    LinkView,
    RequestResult,
    RuntimeClient,
    Snapshot,
    UiRequest,
    VehicleView,
)

Item = Snapshot | EventRecord | RequestResult


def link(**kw: Any) -> LinkView:
    base = LinkView(
        url="/dev/pts/7",
        state="connected",
        protocol="v2",
        rx_frames_per_s=10.0,
        tx_frames_per_s=20.0,
        bad_frames=0,
        vehicle_bad_frames=0,
        latency_p50_s=0.012,
        latency_p99_s=0.031,
        rx_bytes_per_s=320.0,
        tx_bytes_per_s=440.0,
        budget_bytes_per_s=5760.0,
    )
    return replace(base, **kw)


def view(name: str = "quad1", **kw: Any) -> VehicleView:
    base = VehicleView(
        name=name,
        station_mode="hold",
        link=link(),
        vehicle_mode="DISARMED",
        led_on=False,
        calibration_remaining_s=0.0,
        armed=False,
        failsafe="NONE",
        attitude_reported=(0.0, 0.0, 0.0),
        pulses_us=(1000.0, 1000.0, 1000.0, 1000.0),
        telemetry_age_s=0.05,
        position=(0.0, 0.0, 0.0),
        velocity=(0.0, 0.0, 0.0),
        yaw=0.0,
        position_sp=(0.0, 0.0, 0.0),
        yaw_sp=0.0,
        attitude_cmd=(0.0, 0.0, 0.0),
        thrust_cmd_n=0.0,
        thrust_cmd_us=1000.0,
        mocap_age_s=0.01,
    )
    return replace(base, **kw)


def snapshot(t: float, *views: VehicleView, **kw: Any) -> Snapshot:
    return Snapshot(t=t, vehicles=views or (view(),), hl_rate_hz=20.0, **kw)


class ScriptedClient(RuntimeClient):
    def __init__(
        self,
        items: Iterable[Item] = (),
        *,
        per_poll: int | None = None,
        respond: Callable[[UiRequest], RequestResult | None] | None = None,
    ) -> None:
        self.queue: deque[Item] = deque(items)
        self.per_poll = per_poll
        self.requests: list[UiRequest] = []
        self.respond = respond or (lambda r: RequestResult(r, True))
        self.closed = False

    def push(self, *items: Item) -> None:
        self.queue.extend(items)

    def send(self, request: UiRequest) -> None:
        if self.closed:
            raise RuntimeError("client closed")
        self.requests.append(request)
        result = self.respond(request)
        if result is not None:
            self.queue.append(result)

    def poll(self) -> list[Item]:
        n = len(self.queue) if self.per_poll is None else min(self.per_poll, len(self.queue))
        return [self.queue.popleft() for _ in range(n)]

    def close(self) -> None:
        self.closed = True
