"""The runtime's input and output, between ticks: the port, motion capture and UI pipe half of
`Runtime` (runtime.py), split out by concept as a mixin, the way `runtime_requests` is one of
`StationCore`. It decides nothing: bytes and frames go to the core, its output to the ports.

Timing: `select.select` has microsecond timeouts (epoll's are milliseconds). `_wait_until(due)`
handles input until a guard before a tick (`INPUT_GUARD_S`, or 1.5 × the longest recent
handling, at most `INPUT_GUARD_MAX` periods); then it only sleeps (and spins the last
`SPIN_S`), and the tick takes what arrived meanwhile first (`_handle_input(0)`), so handling
input does not delay the tick; only a kill (`is_urgent`) is handled in the guard too, at once,
with what the UI sent before it (`_guard_sleep`). UI requests wait in `_inbox`, in order, until
they are handled.
"""

from __future__ import annotations

import select
import time
from multiprocessing.connection import Connection
from typing import Any

from groundstation.bus import Shutdown, UiRequest
from groundstation.mocap.udp import UdpMocapSource
from groundstation.runtime.core import StationCore
from groundstation.runtime.links import Link
from groundstation.runtime.loop import LoopTrace
from groundstation.runtime.requests import is_urgent
from groundstation.runtime.settings import RuntimeSettings

SPIN_S = 0.0005  # busy-wait this close to a tick instead of sleeping
INPUT_GUARD_S = 0.002  # input arriving this close to a tick is handled by the tick, first;
INPUT_GUARD_MAX = 0.3  # more if handling input took longer lately (at most this many periods)


class RuntimeIO:
    """Link, mocap and UI input and output; `Runtime` provides the state declared here, `now`,
    `stop` and `_begin_shutdown`."""

    settings: RuntimeSettings
    core: StationCore
    links: dict[str, Link]
    mocap: UdpMocapSource | None
    conn: Connection | None
    trace: LoopTrace
    _inbox: list[UiRequest]  # received from the UI, not yet handled
    _stop: bool

    def now(self) -> float:
        raise NotImplementedError

    def stop(self, reason: str = "") -> None:
        raise NotImplementedError

    def _begin_shutdown(self, t: float) -> None:
        raise NotImplementedError

    def _service_links(self, t: float) -> None:
        for name, link in self.links.items():
            ev = link.service(t)
            if ev is not None:
                self.core.on_link(t, name, ev.state, ev.detail, link.reconnects)

    def _read_links(self, t: float, ready: set[int] | None) -> None:
        for name, link in self.links.items():
            fd = link.fileno()
            if link.port is None or (ready is not None and fd is not None and fd not in ready):
                continue
            data, ev = link.read(t)
            if data:
                self.core.on_rx(t, name, data)
            if ev is not None:
                self.core.on_link(t, name, ev.state, ev.detail, link.reconnects)

    def _write_links(self, t: float) -> None:
        for name, link in self.links.items():
            data = self.core.take_output(t, name)
            if not data:
                continue
            _, ev = link.write(t, data)
            self.core.on_dropped(name, link.dropped)
            if ev is not None:
                self.core.on_link(t, name, ev.state, ev.detail, link.reconnects)

    def _receive(self, t: float) -> None:
        """Move what the UI sent into the inbox (in order)."""
        assert self.conn is not None
        try:
            while self.conn.poll():
                self._inbox.append(self.conn.recv())
        except (EOFError, OSError):
            self._begin_shutdown(t)
            self.stop("the UI closed the pipe")

    def _handle_inbox(self, t: float) -> None:
        inbox, self._inbox = self._inbox, []
        for req in inbox:
            if isinstance(req, Shutdown):
                self._begin_shutdown(t)
            self.core.handle(t, req)

    def _guard_sleep(self, seconds: float) -> None:
        """Sleep through the guard before a tick. Requests arriving now wait for the tick
        (which takes them first), except a kill: it, and what the UI sent before it, is
        handled and written at once, so a kill never waits for the tick."""
        if self.conn is None:
            select.select([], [], [], seconds)
            return
        end = time.monotonic() + seconds
        while not self._stop and (left := end - time.monotonic()) > 0.0:
            try:
                ready, _, _ = select.select([self.conn], [], [], left)
            except (InterruptedError, OSError, ValueError):
                ready = []
            if not ready:
                return
            t = self.now()
            self._receive(t)
            if any(is_urgent(r) for r in self._inbox):
                self._handle_inbox(t)
                self._write_links(t)

    def _inputs(self) -> tuple[list[Any], bool]:
        """What to select on; True if some open port has no fd and must be polled."""
        rlist: list[Any] = []
        polled = False
        for link in self.links.values():
            fd = link.fileno()
            if fd is not None:
                rlist.append(fd)
            elif link.port is not None:
                polled = True
        if self.mocap is not None:
            rlist.append(self.mocap.sock)
        if self.conn is not None:
            rlist.append(self.conn)
        return rlist, polled

    def _handle_input(self, timeout: float) -> bool:
        """Wait up to `timeout` for input and handle what came; True if something was ready."""
        rlist, polled = self._inputs()
        if polled:
            timeout = min(timeout, 0.002)
        called = time.monotonic()
        try:
            ready, _, _ = select.select(rlist, [], [], timeout)
        except (InterruptedError, OSError, ValueError):
            ready = []
        self.trace.waited(called, timeout, time.monotonic(), bool(ready))
        if not ready and not polled and not self._inbox:
            return False
        t = self.now()
        fds = {r if isinstance(r, int) else r.fileno() for r in ready}
        if self.mocap is not None and self.mocap.sock.fileno() in fds:
            for name, frame in self.mocap.poll(t):
                self.core.on_mocap(t, name, frame)
        if self.conn is not None and self.conn.fileno() in fds:
            self._receive(t)
        self._handle_inbox(t)  # with what the guard received and kept for the tick
        self._read_links(t, fds if not polled else None)
        self._write_links(t)  # kill and other commands go out at once
        self.trace.handled_input(time.monotonic())
        return bool(ready)

    def _wait_until(self, due: float) -> None:
        """Handle input until the guard (`LoopTrace.input_guard`) before monotonic `due`, then sleep
        and, for the last `SPIN_S`, spin: input arriving in the guard waits for the tick
        (which takes it first), so that handling it cannot delay the tick."""
        trace = self.trace
        while not self._stop:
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
                self._handle_input(until_guard)
                continue
            self._guard_sleep(remaining)  # the guard: a sleep (a kill is still handled at once)
            trace.waited(now, remaining, time.monotonic(), False)
