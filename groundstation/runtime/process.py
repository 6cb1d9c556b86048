"""The runtime's process boundary: the child process (`RuntimeProcess`, what the UI holds),
its entry point, the bounded outbox that writes the pipe to the UI from a thread, and the
`RunSummary` sent up that pipe last.

The child starts a session of its own (see `_child_main`) and ignores SIGINT: the parent
decides when it stops (`Shutdown`, or the pipe closing).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Any

from groundstation.bus import (
    EventRecord,
    RequestResult,
    RuntimeClient,
    Shutdown,
    Snapshot,
    UiRequest,
)

if TYPE_CHECKING:
    from groundstation.runtime.shell import RuntimeOptions


@dataclass(frozen=True)
class RunSummary:
    """What a finished run measured (sent up the pipe last)."""

    duration_s: float
    ticks: int
    rate_hz: float
    period_error_p50_s: float | None
    period_error_p99_s: float | None
    period_error_max_s: float
    overruns: int
    cpu_user_s: float
    cpu_system_s: float
    log_path: str
    latency: dict[str, tuple[float | None, float | None]]  # vehicle → (p50, p99) [s]
    reconnects: dict[str, int]
    error: str | None = None
    scheduling: str = "normal"
    trace: dict[str, Any] = field(default_factory=dict)  # LoopTrace.summary(): late ticks, why


class Outbox:
    """Bounded queue to the UI pipe, written by a thread: the loop never blocks on the UI."""

    def __init__(self, conn: Connection | None, max_items: int = 2000) -> None:
        self.conn = conn
        self._q: deque[object] = deque(maxlen=max_items)
        self._snapshot: Snapshot | None = None
        self._cv = threading.Condition()
        self._closed = False
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name="ui-outbox", daemon=True)
        if conn is not None:
            self._thread.start()

    def put(self, item: object) -> None:
        if self.conn is None:
            return
        with self._cv:
            if isinstance(item, Snapshot):
                if self._snapshot is not None:
                    self.dropped += 1
                self._snapshot = item  # only the newest matters
            else:
                if len(self._q) == self._q.maxlen:
                    self.dropped += 1
                self._q.append(item)
            self._cv.notify()

    def _run(self) -> None:
        assert self.conn is not None
        while True:
            with self._cv:
                while not self._q and self._snapshot is None and not self._closed:
                    self._cv.wait()
                if not self._q and self._snapshot is None and self._closed:
                    return
                items = list(self._q)
                self._q.clear()
                if self._snapshot is not None:
                    items.append(self._snapshot)
                    self._snapshot = None
            try:
                for it in items:
                    self.conn.send(it)
            except (BrokenPipeError, EOFError, OSError):
                return

    def close(self, timeout: float = 2.0) -> None:
        with self._cv:
            self._closed = True
            self._cv.notify()
        if self._thread.is_alive():
            self._thread.join(timeout)


def _child_main(conn: Connection, opts: RuntimeOptions) -> None:
    """Entry point of the runtime process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when we stop
    # A session of its own: with autogroup scheduling (Linux's default) a session is one
    # scheduling group, so in the UI's session the loop would share the drawing UI's CPU
    # share and wake up behind it. It needs nothing from the terminal (SIGINT is ignored, a
    # hang-up reaches it as the pipe closing). No privileges needed; a no-op without autogroup.
    with contextlib.suppress(OSError):
        os.setsid()
    from groundstation.runtime.shell import Runtime

    try:
        rt = Runtime(opts, conn)
    except Exception as e:
        with contextlib.suppress(Exception):
            conn.send(EventRecord(0.0, "error", f"runtime failed to start: {e}"))
            conn.send(_failed_summary(opts, f"{type(e).__name__}: {e}"))
        return
    signal.signal(signal.SIGTERM, lambda *_: rt.stop("SIGTERM"))
    rt.run()
    with contextlib.suppress(Exception):
        conn.close()


def _failed_summary(opts: RuntimeOptions, error: str) -> RunSummary:
    return RunSummary(0.0, 0, opts.settings.rate_hz, None, None, 0.0, 0, 0.0, 0.0,
                      str(opts.log_path or ""), {}, {}, error)  # fmt: skip


class RuntimeProcess(RuntimeClient):
    """The runtime in a child process (spawned), joined by a pipe: what the UI holds."""

    def __init__(self, opts: RuntimeOptions) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(
            target=_child_main, args=(child, opts), name="quadlink-runtime", daemon=True
        )
        self.proc.start()
        child.close()
        self.opts = opts
        self.summary: RunSummary | None = None
        self._backlog: list[Snapshot | EventRecord | RequestResult] = []
        self._ended = False
        self._last_t = 0.0  # runtime clock of the newest snapshot

    @property
    def pid(self) -> int | None:
        return self.proc.pid

    def send(self, request: UiRequest) -> None:
        try:
            self._conn.send(request)
        except (BrokenPipeError, EOFError, OSError):
            self._note_end()

    def _note_end(self) -> None:
        if not self._ended:
            self._ended = True
            code = self.proc.exitcode
            why = (
                "" if self.summary is None or not self.summary.error else f": {self.summary.error}"
            )
            self._backlog.append(
                EventRecord(self._last_t, "error", f"runtime process ended (exit {code}){why}")
            )

    def _drain(self) -> None:
        try:
            while self._conn.poll():
                m = self._conn.recv()
                if isinstance(m, RunSummary):
                    self.summary = m
                else:
                    if isinstance(m, Snapshot):
                        self._last_t = m.t
                    self._backlog.append(m)
        except (EOFError, OSError):
            if self.summary is None:
                self._note_end()

    def poll(self) -> list[Snapshot | EventRecord | RequestResult]:
        if not self._conn.closed:
            self._drain()
        out, self._backlog = self._backlog, []
        return out

    def wait(self, predicate: Callable[[], bool], timeout: float, every: float = 0.02) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(every)
        return predicate()

    def close(self) -> None:
        """Stop the runtime (see `stop`)."""
        self.stop()

    def stop(self, timeout: float = 10.0) -> RunSummary | None:
        """Ask the runtime to stop (disarming armed vehicles), wait for its summary."""
        if self.proc.is_alive():
            self.send(Shutdown())
            end = time.monotonic() + timeout
            while time.monotonic() < end and self.summary is None and self.proc.is_alive():
                if not self._conn.closed:
                    self._drain()
                time.sleep(0.01)
            self.proc.join(max(0.1, end - time.monotonic()))
            if self.proc.is_alive():
                self.proc.terminate()
                self.proc.join(2.0)
        if not self._conn.closed:
            self._drain()
            self._conn.close()
        return self.summary
