"""The replay bar: playing or paused, replay time / duration, speed, and the next event."""

from __future__ import annotations

from rich.text import Text
from textual.widgets import Static

from groundstation.tui.replay.controls import ReplayControls, upcoming


def replay_text(rc: ReplayControls) -> Text:
    t = Text()
    if rc.playing:
        t.append(" ▶ PLAYING ", "bold black on green")
    else:
        t.append(" ⏸ PAUSED ", "bold black on yellow")
    tl = rc.timeline
    t.append(f"  {rc.t - tl.t0:7.1f} / {tl.t_end - tl.t0:.1f} s", "bold")
    t.append(f"  speed {rc.speed:g}×", "bold cyan")
    nxt = upcoming(rc)
    t.append("  next event ", "dim")
    if nxt is None:
        t.append("none", "dim")
    else:
        t.append(f"{nxt[1]} @ {nxt[0]:.1f} s", "bold")
    return t


class ReplayBar(Static):
    """One line; repainted from the client after every poll and every replay key."""

    def __init__(self, controls: ReplayControls, *, id: str | None = None) -> None:
        super().__init__("", id=id)
        self.controls = controls
        self.plain = ""

    def refresh_from_client(self) -> None:
        text = replay_text(self.controls)
        if text.plain != self.plain:
            self.plain = text.plain
            self.update(text, layout=False)
