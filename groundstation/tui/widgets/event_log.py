"""The event log: runtime events, request results and the operator's own actions, newest last."""

from __future__ import annotations

from collections import deque

from rich.text import Text
from textual.widgets import RichLog

LEVEL_STYLE = {"info": "", "warning": "bold yellow", "error": "bold white on red", "op": "cyan"}


class EventLog(RichLog):
    """A bounded RichLog that never takes focus (the arrow keys belong to the nudges)."""

    can_focus = False

    def __init__(self, *, max_lines: int = 1000, id: str | None = None) -> None:
        super().__init__(max_lines=max_lines, wrap=True, markup=False, highlight=False, id=id)
        self.lines_plain: deque[str] = deque(maxlen=max_lines)  # what was written, for tests

    def add(self, t: float | None, level: str, message: str) -> None:
        stamp = "       —  " if t is None else f"{t:8.1f} s "
        tag = {"warning": "WARN ", "error": "ERROR", "op": "  >> "}.get(level, "     ")
        self.write(Text.assemble((stamp, "dim"), (tag + " ", LEVEL_STYLE.get(level, "")), message))
        self.lines_plain.append(f"{stamp}{tag} {message}")
