"""Whether the runtime's loop goes on: a stop asked for (and why), a shutdown begun (and when).

`Runtime` owns one `Lifecycle` and hands it to its `RuntimeIO`: the input side begins a
shutdown when the UI asks for one and stops the loop when the UI's pipe closes; the loop stops
once a shutdown's disarm acknowledgements are in (or their grace is over). Times are
arguments (the runtime clock, seconds).
"""

from __future__ import annotations


class Lifecycle:
    """Owns the stop flag, the reason for stopping, and the time a shutdown began."""

    def __init__(self) -> None:
        self.stopped = False
        self.reason = ""
        self.shutdown_t: float | None = None

    def stop(self, reason: str = "") -> None:
        """End the loop (it returns before its next tick)."""
        self.stopped = True
        self.reason = reason

    def begin_shutdown(self, t: float) -> None:
        """A shutdown began at `t` (the first time only)."""
        if self.shutdown_t is None:
            self.shutdown_t = t
