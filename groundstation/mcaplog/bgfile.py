"""A write-only binary file whose writes happen on a background thread.

Why: a `write()` to the page cache normally takes microseconds, but under memory pressure or
heavy disk traffic the kernel throttles writers (dirty-page balancing) for milliseconds, which
a 20–100 Hz loop feels as period error. `BackgroundFile` returns at once from `write` and
`flush` (it only queues bytes) and keeps `tell()` exact, which is all `mcap.writer.Writer`
needs; a daemon thread does the actual writes, in order. `close()` drains the queue, then
closes the file. If the disk fails, the error is raised by the next call (and by `close`).
"""

from __future__ import annotations

import threading
from collections import deque
from pathlib import Path
from typing import IO


class BackgroundFile:
    def __init__(self, path: str | Path) -> None:
        self._f: IO[bytes] = open(path, "wb")  # noqa: SIM115 (closed by the thread's owner)
        self._q: deque[bytes | None] = deque()  # None: flush marker
        self._cv = threading.Condition()
        self._pos = 0
        self._closing = False
        self._error: BaseException | None = None
        self.max_backlog = 0  # bytes queued at most (diagnostics)
        self._backlog = 0
        self._thread = threading.Thread(target=self._run, name="log-writer", daemon=True)
        self._thread.start()

    def _check(self) -> None:
        if self._error is not None:
            raise OSError(f"log write failed: {self._error}") from self._error

    def write(self, data: bytes | bytearray | memoryview) -> int:
        self._check()
        b = bytes(data)
        with self._cv:
            self._q.append(b)
            self._pos += len(b)
            self._backlog += len(b)
            self.max_backlog = max(self.max_backlog, self._backlog)
            self._cv.notify()
        return len(b)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        self._check()
        with self._cv:
            self._q.append(None)
            self._cv.notify()

    def writable(self) -> bool:
        return True

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._q and not self._closing:
                    self._cv.wait()
                if not self._q and self._closing:
                    return
                items = list(self._q)
                self._q.clear()
            try:
                for it in items:
                    if it is None:
                        self._f.flush()
                    else:
                        self._f.write(it)
                        with self._cv:
                            self._backlog -= len(it)
            except BaseException as e:  # reported by the next call on the writing side
                self._error = e
                return

    def close(self) -> None:
        with self._cv:
            self._closing = True
            self._cv.notify()
        self._thread.join()
        try:
            self._f.flush()
        finally:
            self._f.close()
        self._check()

    @property
    def closed(self) -> bool:
        return self._f.closed
