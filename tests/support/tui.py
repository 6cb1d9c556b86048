"""Reading a Textual app's screen in tests."""

from __future__ import annotations

from groundstation.tui.app import QuadlinkApp


def screen_text(app: QuadlinkApp) -> str:
    """What the terminal shows, as plain text (one line per row)."""
    return "\n".join(strip.text for strip in app.screen._compositor.render_strips())
