"""The command palette (ctrl+p): what a keyboard-only operator may reach by name.

Only commands that cannot fly anything: open the scenario panel, start a coupling scenario (the
runtime refuses one that cannot start, and says why), replay seeks, the theme, a screenshot,
help. Never arm, take-off, set points or gains: those stay on their own keys, in the footer and
the help screen (`bindings.py`), so that no fuzzy match can fly a vehicle. Textual's own system
commands (quit, keys, maximise, ...) are not offered either: `QuadlinkApp.COMMANDS` holds only
this provider.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from textual.command import DiscoveryHit, Hit, Hits, Provider

from groundstation.bus import StartScenario
from groundstation.tui.bindings import SEEK_FINE_S, SEEK_S
from groundstation.tui.widgets.scenario_panel import SCENARIOS

Command = tuple[str, str, Callable[[], object]]  # name, help, what it does


def palette_commands(app: Any) -> list[Command]:
    """The palette's commands for `app` (a `QuadlinkApp`) now, live or in a replay."""
    out: list[Command] = []
    if app.replay is None:
        out.append(("Scenarios: open or close the panel", "the scenario panel (s)",
                    app.run_scenarios_action))  # fmt: skip
        for name, what in SCENARIOS:
            out.append((f"Start scenario {name}", what, _start(app, name)))
    else:
        seeks = (("back", -SEEK_S), ("forward", SEEK_S), ("back", -SEEK_FINE_S),
                 ("forward", SEEK_FINE_S))  # fmt: skip
        for word, dt in seeks:
            out.append((f"Replay: seek {word} {abs(dt):g} s", "move the replay",
                        _seek(app, dt)))  # fmt: skip
        out.append(("Replay: next event", "jump to the next logged event",
                    app.action_replay_next_event))  # fmt: skip
        out.append(("Replay: play / pause", "toggle the replay", app.action_replay_toggle))
    out.append(("Theme: change", "pick the colour theme", app.action_change_theme))
    out.append(("Screenshot: save an SVG", "of the screen, in the current directory",
                app.palette_screenshot))  # fmt: skip
    out.append(("Help: keys", "every key and what it does", app.action_help))
    return out


def _start(app: Any, name: str) -> Callable[[], None]:
    return lambda: app.send(StartScenario(name))


def _seek(app: Any, dt: float) -> Callable[[], None]:
    return lambda: app.action_replay_seek(dt)


class QuadlinkCommands(Provider):
    """`palette_commands` as Textual command-palette hits."""

    def _commands(self) -> list[Command]:
        return palette_commands(self.app)

    async def discover(self) -> Hits:
        for name, what, run in self._commands():
            yield DiscoveryHit(name, run, help=what)

    async def search(self, query: str) -> Hits:
        matcher = self.matcher(query)
        for name, what, run in self._commands():
            score = matcher.match(name)
            if score > 0:
                yield Hit(score, matcher.highlight(name), run, text=name, help=what)
