"""The runtime's end of the UI pipe: a bounded outbox written by a thread of its own.

The loop puts snapshots, events and answers and never blocks on the UI: only the newest
snapshot is kept, other items up to a bound; what overflows is counted in `dropped`.
"""

from __future__ import annotations

import threading
from collections import deque
from multiprocessing.connection import Connection

from groundstation.bus import Snapshot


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
