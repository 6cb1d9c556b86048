"""The record of what clients asked: one line per command, with its source address and what
became of it (accepted, refused and why), for the operator's event log (MCAP). Pure.

A flood must not flood the log: at most `per_s` lines per source in each second; the rest of
that second is counted and summed up in one line when it ends ("930 more from … within 1 s:
refused unsigned ×930"), and so are refusals not worth a line of their own (a client's
unsigned HEARTBEATs). Nothing secret ever goes in (no message fields of SETUP_SIGNING).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


@dataclass
class _Window:
    start: float
    lines: int = 0
    held: Counter[str] = field(default_factory=Counter)


class CommandAudit:
    """Owns the lines not yet taken and each source's rate window."""

    def __init__(self, per_s: int = 10) -> None:
        self.per_s = per_s
        self._lines: list[str] = []
        self._windows: dict[str, _Window] = {}
        self.held_total = 0  # lines summed up instead of written, so far

    def note(self, text: str) -> None:
        """A line about the bridge itself (no source: never rate limited)."""
        self._lines.append(f"mavlink: {text}")

    def line(self, t: float, source: str, text: str, kind: str) -> None:
        """A line about what `source` sent (`kind` sums it up if it is held: "refused
        unsigned", "accepted arm" …)."""
        w = self._window(t, source)
        if w.lines < self.per_s:
            w.lines += 1
            self._lines.append(f"mavlink: {text} (from {source})")
        else:
            w.held[kind] += 1
            self.held_total += 1

    def count(self, t: float, source: str, kind: str) -> None:
        """Something from `source` worth counting, not a line of its own (a refused HEARTBEAT):
        summed up with the held lines when its second ends."""
        w = self._window(t, source)
        w.held[kind] += 1

    def take(self, t: float) -> list[str]:
        """The lines so far (cleared), with the summaries of the windows that ended by `t`."""
        for source, w in list(self._windows.items()):
            if t - w.start >= 1.0:
                self._flush(source, w)
                del self._windows[source]
        out, self._lines = self._lines, []
        return out

    def _window(self, t: float, source: str) -> _Window:
        w = self._windows.get(source)
        if w is None or t - w.start >= 1.0:
            if w is not None:
                self._flush(source, w)
            w = self._windows[source] = _Window(t)
        return w

    def _flush(self, source: str, w: _Window) -> None:
        if w.held:
            n = sum(w.held.values())
            what = ", ".join(f"{k} ×{c}" for k, c in w.held.most_common())
            self._lines.append(f"mavlink: {n} more from {source} within 1 s: {what}")
            w.held.clear()
