"""The runtime's input guard, in process: a real `Runtime`, a real pty, a real pipe from the UI.

In the guard before a tick the loop only sleeps, so that handling input cannot delay the tick;
what arrives then is kept for the tick. A kill is the exception: it goes out at once, with
what the UI sent before it, in order. (Latencies are measured in benchmarks/kill_latency.py.)
"""

from __future__ import annotations

import multiprocessing as mp
import os
import select
from collections.abc import Iterator
from pathlib import Path

import pytest

from groundstation.bus import VehicleAction
from groundstation.protocol.messages import Command, CommandKind
from groundstation.protocol.parser import vehicle_decoder
from groundstation.runtime.shell import Runtime, RuntimeOptions
from groundstation.runtime.vehicle import VehiclePort
from groundstation.station.config import default_vehicles


def _commands(fd: int, wait_s: float = 0.2) -> list[CommandKind]:
    """The commands the vehicle's end of the pty has received (waits ``wait_s`` for more)."""
    dec, out = vehicle_decoder(), []
    while select.select([fd], [], [], wait_s)[0]:
        out += [m.kind for m in dec.feed(os.read(fd, 4096)) if isinstance(m, Command)]
    return out


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[tuple[Runtime, mp.connection.Connection, int]]:
    master, slave = os.openpty()
    ui, child = mp.Pipe(duplex=True)
    rt = Runtime(
        RuntimeOptions(
            vehicles=default_vehicles(1),
            links=(VehiclePort("quad1", os.ttyname(slave)),),
            log_path=str(tmp_path / "gs.mcap"),
        ),
        child,
    )
    rt._service_links(0.0)  # opens the port
    assert rt.links["quad1"].port is not None
    try:
        yield rt, ui, master
    finally:
        rt.writer.close()
        for link in rt.links.values():
            link.close()
        os.close(slave)
        os.close(master)


def test_a_request_in_the_guard_waits_for_the_tick(
    rig: tuple[Runtime, mp.connection.Connection, int],
) -> None:
    rt, ui, port = rig
    ui.send(VehicleAction("quad1", "arm"))
    rt._guard_sleep(0.1)
    assert _commands(port) == []  # received, kept for the tick
    rt._handle_input(0.0)  # the tick takes it first
    assert _commands(port) == [CommandKind.ARM]


def test_a_kill_in_the_guard_goes_out_at_once_after_what_came_before_it(
    rig: tuple[Runtime, mp.connection.Connection, int],
) -> None:
    rt, ui, port = rig
    ui.send(VehicleAction("quad1", "arm"))
    ui.send(VehicleAction("quad1", "kill"))
    rt._guard_sleep(0.1)
    assert _commands(port) == [CommandKind.ARM, CommandKind.KILL]  # in the order sent
    rt._handle_input(0.0)
    assert _commands(port) == []  # nothing handled twice
