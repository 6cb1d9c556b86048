"""Driving and reading the real Textual app in tests."""

from __future__ import annotations

from textual.pilot import Pilot

from groundstation.tui.app import QuadlinkApp
from groundstation.tui.scripted import ScriptedClient


def screen_text(app: QuadlinkApp) -> str:
    """What the terminal shows, as plain text (one line per row)."""
    return "\n".join(strip.text for strip in app.screen._compositor.render_strips())


async def settle(pilot: Pilot[None], s: float = 0.15) -> None:
    """Let the poll timer hand every queued item to the app, then let it draw."""
    app = pilot.app
    assert isinstance(app, QuadlinkApp) and isinstance(app.client, ScriptedClient)
    for _ in range(100):
        if not app.client.queue and app.snapshot is not None:
            break
        await pilot.pause(0.05)
    await pilot.pause(s)
