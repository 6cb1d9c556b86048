"""The runtime's process boundary: the child process (`RuntimeProcess`, what the UI holds),
and its entry point. The child's end of the pipe is `Outbox` (runtime/outbox.py); the
`RunSummary` it sends up last is in `groundstation.bus`.

The child starts a session of its own (see `_child_main`) and ignores SIGINT: the parent
decides when it stops (`Shutdown`, or the pipe closing).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING

from groundstation.bus import (
    EventRecord,
    RequestResult,
    RunSummary,
    RuntimeClient,
    Shutdown,
    Snapshot,
    UiRequest,
)

if TYPE_CHECKING:
    from groundstation.runtime.shell import RuntimeOptions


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
