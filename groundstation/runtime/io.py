"""The runtime's input and output, between ticks: ports, motion capture and the UI pipe.

`RuntimeIO` is the part of `Runtime` (`groundstation.runtime.shell`) that moves bytes and
frames: in to the core, its output out to the ports. It decides nothing.

Timing: `select.select` has microsecond timeouts (epoll's are milliseconds). `_wait_until(due)`
handles input until a guard before a tick (`INPUT_GUARD_S`, or 1.5 × the longest recent
handling, at most `INPUT_GUARD_MAX` periods); then it only sleeps (and spins the last
`SPIN_S`), and the tick takes what arrived meanwhile first (`handle_input(0)`), so handling
input does not delay the tick; only a kill (`is_urgent`) is handled in the guard too, at once,
with what the UI sent before it (`guard_sleep`). UI requests wait in the inbox, in order, until
they are handled.
"""

from __future__ import annotations

import select
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from groundstation.bus import Shutdown, UiRequest
from groundstation.mavlink.endpoint import MavlinkEndpoint
from groundstation.mocap.udp import MocapSource
from groundstation.runtime.core import StationCore
from groundstation.runtime.lifecycle import Lifecycle
from groundstation.runtime.links import Link
from groundstation.runtime.loop import LoopTrace
from groundstation.runtime.requests import is_urgent
from groundstation.runtime.settings import RuntimeSettings

SPIN_S = 0.0005  # busy-wait this close to a tick instead of sleeping
INPUT_GUARD_S = 0.002  # input arriving this close to a tick is handled by the tick, first;
INPUT_GUARD_MAX = 0.3  # more if handling input took longer lately (at most this many periods)


class RuntimeIO:
    """Link, mocap and UI input and output.

    Owns the inbox (requests received from the UI, not yet handled). Is handed, by the
    `Runtime` that owns them: the core, the links, the mocap source, the UI's end of the pipe
    (None: no UI), the loop's settings and trace, its lifecycle (a Shutdown request begins a
    shutdown, a closed pipe stops the loop), its clock (`now`, runtime seconds) and the MAVLink
    bridge (None: none), whose requests take the UI's path into the core, after the UI's.
    """

    def __init__(
        self,
        core: StationCore,
        links: dict[str, Link],
        mocap: MocapSource | None,
        conn: Connection | None,
        settings: RuntimeSettings,
        trace: LoopTrace,
        lifecycle: Lifecycle,
        now: Callable[[], float],
        mavlink: MavlinkEndpoint | None = None,
    ) -> None:
        self.core = core
        self.links = links
        self.mocap = mocap
        self.conn = conn
        self.settings = settings
        self.trace = trace
        self.lifecycle = lifecycle
        self.now = now
        self.mavlink = mavlink
        self.inbox: list[UiRequest] = []  # received from the UI, not yet handled

    def service_links(self, t: float) -> None:
        """Open or reopen the links that are due; their state changes go to the core."""
        for name, link in self.links.items():
            ev = link.service(t)
            if ev is not None:
                self.core.on_link(t, name, ev.state, ev.detail, link.reconnects)

    def read_links(self, t: float, ready: set[int] | None) -> None:
        """Read the open ports (those in `ready`, or all if None) into the core."""
        for name, link in self.links.items():
            fd = link.fileno()
            if link.port is None or (ready is not None and fd is not None and fd not in ready):
                continue
            data, ev = link.read(t)
            if data:
                self.core.on_rx(t, name, data)
            if ev is not None:
                self.core.on_link(t, name, ev.state, ev.detail, link.reconnects)

    def write_links(self, t: float) -> None:
        """Write what the core queued for each port."""
        for name, link in self.links.items():
            data = self.core.take_output(t, name)
            if not data:
                continue
            _, ev = link.write(t, data)
            self.core.on_dropped(name, link.dropped)
            if ev is not None:
                self.core.on_link(t, name, ev.state, ev.detail, link.reconnects)

    def receive(self, t: float) -> None:
        """Move what the UI sent into the inbox (in order)."""
        assert self.conn is not None
        try:
            while self.conn.poll():
                self.inbox.append(self.conn.recv())
        except (EOFError, OSError):
            self.lifecycle.begin_shutdown(t)
            self.lifecycle.stop("the UI closed the pipe")

    def handle_inbox(self, t: float) -> None:
        """Hand every request in the inbox to the core, in order (a Shutdown also begins one)."""
        inbox, self.inbox = self.inbox, []
        for req in inbox:
            if isinstance(req, Shutdown):
                self.lifecycle.begin_shutdown(t)
            if self.mavlink is not None:
                self.mavlink.operator(t, req)  # the operator's kill latches MAVLink arming
            self.core.handle(t, req)

    def handle_mavlink(self, t: float) -> None:
        """Hand what MAVLink clients asked to the core, as the UI's requests are (after them)."""
        if self.mavlink is None:
            return
        for req in self.mavlink.receive(t):
            self.core.handle(t, req)

    def guard_sleep(self, seconds: float) -> None:
        """Sleep through the guard before a tick. Requests arriving now wait for the tick
        (which takes them first), except a kill: it, and what the UI sent before it, is
        handled and written at once, so a kill never waits for the tick."""
        if self.conn is None:
            select.select([], [], [], seconds)
            return
        end = time.monotonic() + seconds
        while not self.lifecycle.stopped and (left := end - time.monotonic()) > 0.0:
            try:
                ready, _, _ = select.select([self.conn], [], [], left)
            except (InterruptedError, OSError, ValueError):
                ready = []
            if not ready:
                return
            t = self.now()
            self.receive(t)
            if any(is_urgent(r) for r in self.inbox):
                self.handle_inbox(t)
                self.write_links(t)

    def inputs(self) -> tuple[list[Any], bool]:
        """What to select on; True if some open port has no fd and must be polled."""
        rlist: list[Any] = []
        polled = False
        for link in self.links.values():
            fd = link.fileno()
            if fd is not None:
                rlist.append(fd)
            elif link.port is not None:
                polled = True
        if self.mocap is not None and (fd := self.mocap.fileno()) is not None:
            rlist.append(fd)
        if self.mavlink is not None and (fd := self.mavlink.fileno()) is not None:
            rlist.append(fd)
        if self.conn is not None:
            rlist.append(self.conn)
        return rlist, polled

    def handle_input(self, timeout: float) -> bool:
        """Wait up to `timeout` for input and handle what came; True if something was ready."""
        rlist, polled = self.inputs()
        if polled:
            timeout = min(timeout, 0.002)
        called = time.monotonic()
        try:
            ready, _, _ = select.select(rlist, [], [], timeout)
        except (InterruptedError, OSError, ValueError):
            ready = []
        self.trace.waited(called, timeout, time.monotonic(), bool(ready))
        if not ready and not polled and not self.inbox:
            return False
        t = self.now()
        fds = {r if isinstance(r, int) else r.fileno() for r in ready}
        if self.mocap is not None and self.mocap.fileno() in fds:
            for name, frame in self.mocap.poll(t):
                self.core.on_mocap(t, name, frame)
        if self.conn is not None and self.conn.fileno() in fds:
            self.receive(t)
        self.handle_inbox(t)  # with what the guard received and kept for the tick
        self.handle_mavlink(t)  # non-blocking; after the UI's (a kill there comes first)
        self.read_links(t, fds if not polled else None)
        self.write_links(t)  # kill and other commands go out at once
        self.trace.handled_input(time.monotonic())
        return bool(ready)

    def wait_until(self, due: float) -> None:
        """Handle input until the guard (`LoopTrace.input_guard`) before monotonic `due`, then sleep
        and, for the last `SPIN_S`, spin: input arriving in the guard waits for the tick
        (which takes it first), so that handling it cannot delay the tick."""
        trace = self.trace
        while not self.lifecycle.stopped:
            now = time.monotonic()
            trace.waiting(now)
            remaining = due - now - SPIN_S
            if remaining <= 0.0:
                trace.spinning(now)
                while time.monotonic() < due:
                    pass
                return
            guard = trace.input_guard(INPUT_GUARD_S, INPUT_GUARD_MAX * self.settings.dt)
            until_guard = due - guard - now
            if until_guard > 0.0:
                self.handle_input(until_guard)
                continue
            self.guard_sleep(remaining)  # the guard: a sleep (a kill is still handled at once)
            trace.waited(now, remaining, time.monotonic(), False)
