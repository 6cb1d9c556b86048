"""The operator's terminal UI (Textual): `run_tui(client)` opens it on a `RuntimeClient`.

Messages go up (widgets post `messages.Request`; the app sends it to the runtime), state comes
down (the app sets each panel's reactive `view` from the latest `bus.Snapshot`). Nothing here
decides anything about flight: validation beyond "is it a number" is the runtime's.
"""

from groundstation.tui.app import QuadlinkApp, run_tui

__all__ = ["QuadlinkApp", "run_tui"]
