"""The help screen: every binding (key, id, what it does), generated from the app's bindings."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Footer, Static


def bindings_table(bindings: list[Binding], key_display: Callable[[Binding], str]) -> Table:
    table = Table(box=None, pad_edge=False, show_header=True, header_style="bold")
    table.add_column("key", style="bold cyan", no_wrap=True)
    table.add_column("id", style="dim", no_wrap=True)
    table.add_column("does")
    for b in bindings:
        if b.system:
            continue
        keys = " / ".join(key_display(Binding(k.strip(), b.action)) for k in b.key.split(","))
        style = "bold white on red" if b.id == "kill" else ""
        table.add_row(
            Text(keys, style or "bold cyan"), b.id or "", Text(b.tooltip or b.description, style)
        )
    return table


class HelpScreen(ModalScreen[None]):
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape,question_mark,f1,q", "dismiss", "Close help", id="help-close"),
    ]

    def __init__(self, bindings: list[Binding]) -> None:
        super().__init__(id="help")
        self.app_bindings = bindings

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="help-box"):
            yield Static(
                Text.assemble(
                    (
                        " ctrl+k KILLS EVERY MOTOR at once, from any screen, no confirmation. ",
                        "bold white on red",
                    ),
                    "\nSet points are staged: type them (x y z r jump into the selected",
                    " vehicle's fields) or nudge them, then apply every vehicle's with ",
                    ("u", "bold cyan"),
                    ", Enter in a field, or the Update button. Esc leaves a field. Letter keys",
                    " act on the selected vehicle (▶ name ◀), and only while no field has focus.",
                ),
                id="help-intro",
            )
            yield Static(
                bindings_table(self.app_bindings, self.app.get_key_display), id="help-table"
            )
        yield Footer()
