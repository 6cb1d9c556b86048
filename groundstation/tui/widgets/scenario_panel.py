"""Scenarios and gains: start static-coupling or intercept, see the schedule, edit PD gains live.

A panel in the main screen (toggled with `s`), not a modal: the vehicles stay visible and live
while the operator edits gains, and a translucent modal would cost a blended full-screen repaint
for every background update (~50 ms a frame measured here).

Gains come down in every `Snapshot.gains` ({vehicle: {"kp": (x, y, z), "kd": (x, y, z)}}) and are
shown live; the fields below them stage new gains that "Apply" sends as `SetGains` (while a
schedule runs, the runtime retunes the stage in force). The scenarios' gain schedules are shown
as tables of stages (gains, and what leaves each stage), the stage in force of each vehicle
marked from `VehicleView.schedule`; switches arrive as events and are listed as they happen.
Scenarios need a coupling pair (`--pair UPPER:LOWER`); without one the runtime refuses them
and the panel says so.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar

from rich.console import Group
from rich.table import Table
from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.widgets import Button, Input, Label, Static

from groundstation.bus import SetGains, Snapshot, StartScenario
from groundstation.control.schedule import GainSchedule
from groundstation.scenarios.catalogue import INTERCEPT_SCHEDULE, LIVE_SCENARIOS, SCHEDULES
from groundstation.tui.messages import Request
from groundstation.tui.widgets.column import column_id

SCENARIOS = tuple((s.name, s.description) for s in LIVE_SCENARIOS.values())
TERMS = ("kp", "kd")


def _g(v: tuple[float, float, float]) -> str:
    return ",".join(f"{x:g}" for x in v)


def schedule_table(schedule: GainSchedule, snap: Snapshot | None) -> Table:
    """The stages of ``schedule``; ▶ marks each vehicle's stage in force."""
    here: dict[str, list[str]] = {}
    for v in () if snap is None else snap.vehicles:
        if v.schedule is not None and v.schedule.schedule == schedule.name:
            here.setdefault(v.schedule.stage, []).append(f"{v.name} {v.schedule.in_stage_s:.1f}s")
    table = Table(box=None, pad_edge=False, header_style="bold", title_justify="left")
    table.title = f"schedule {schedule.name}"
    for col in ("", "stage", "kp", "kd", "leaves when"):
        table.add_column(col)
    for st in schedule.stages:
        now = here.get(st.name)
        table.add_row(
            Text("▶", "bold cyan") if now else "",
            Text(st.name + (f" ({', '.join(now)})" if now else ""), "bold cyan" if now else ""),
            _g(st.gains.kp),
            _g(st.gains.kd),
            "last stage" if st.advance is None else st.advance.describe(),
        )
    return table


def scenario_text(snap: Snapshot | None) -> Text:
    if snap is None:
        return Text("no state from the runtime yet", "dim")
    t = Text.assemble(("Scenario now: ", "bold"))
    t.append(snap.scenario_status or "none", "bold cyan" if snap.scenario_status else "dim")
    if snap.pair is None:
        t.append("\nno coupling pair: start with --pair UPPER:LOWER to run scenarios", "yellow")
    else:
        t.append(f"\npair: {snap.pair[0]} (upper) above {snap.pair[1]} (lower)", "dim")
    return t


def gains_table(gains: dict[str, dict[str, tuple[float, float, float]]]) -> Table | Text:
    if not gains:
        return Text("no gains reported by the runtime yet", "dim")
    table = Table(box=None, pad_edge=False, header_style="bold")
    table.add_column("vehicle")
    table.add_column("term")
    for ax in "xyz":
        table.add_column(ax, justify="right")
    for vehicle, terms in gains.items():
        for term, triple in terms.items():
            table.add_row(vehicle, term, *(f"{g:.3f}" for g in triple))
    return table


def parse_gains(texts: Sequence[str]) -> tuple[float, float, float]:
    out = []
    for ax, text in zip("xyz", texts, strict=True):
        try:
            g = float(text)
        except ValueError:
            raise ValueError(f"{ax}: {text.strip() or 'empty'!r} is not a number") from None
        if not (math.isfinite(g) and g >= 0.0):
            raise ValueError(f"{ax}: gains must be finite and ≥ 0, got {text.strip()!r}")
        out.append(g)
    return (out[0], out[1], out[2])


class ScenarioPanel(Vertical):
    """Hidden until `open()`; `close()` (or Escape inside it) hides it again."""

    # keyboard-only: the panel takes the focus when it opens (`QuadlinkApp.action_scenarios`);
    # ←/→ pick a scenario, Enter starts the picked one, Esc closes (also ctrl+p: "Start …")
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "close", "Close scenarios", id="scenario-close"),
        Binding("left", "pick(-1)", "Previous scenario", id="scenario-previous"),
        Binding("right", "pick(1)", "Next scenario", id="scenario-next"),
        Binding("enter", "start_picked", "Start scenario", id="scenario-start"),
    ]
    can_focus = True

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.vehicles: list[str] = []
        self._filled: set[str] = set()
        self.display = False
        self.picked = 0  # index in SCENARIOS of the scenario Enter starts

    async def open(self, vehicles: Sequence[str]) -> None:
        if list(vehicles) != self.vehicles or not self.children:
            self.vehicles = list(vehicles)
            self._filled.clear()
            await self.recompose()
        self.display = True
        self._show_picked()
        self._show(getattr(self.app, "snapshot", None))

    def action_close(self) -> None:
        self.close()

    def action_pick(self, step: int) -> None:
        self.picked = (self.picked + step) % len(SCENARIOS)
        self._show_picked()

    def action_start_picked(self) -> None:
        self.post_message(Request(StartScenario(SCENARIOS[self.picked][0])))

    def _show_picked(self) -> None:
        for i, (name, _) in enumerate(SCENARIOS):
            button = self.query_one(f"#start-{name}", Button)
            button.set_class(i == self.picked, "-picked")
            button.label = f"{'▶ ' if i == self.picked else ''}Start {name}"

    def close(self) -> None:
        if self.has_focus_within:
            self.screen.set_focus(None)
        self.display = False

    def compose(self) -> ComposeResult:
        with Horizontal(id="scenario-cols"):
            with Vertical(id="scenario-left"):
                yield Label("SCENARIOS  ←/→ pick, Enter starts; s or Esc closes", classes="section")
                yield Static("", id="scenario-current")
                with Horizontal(id="scenario-buttons"):
                    for name, what in SCENARIOS:
                        button = Button(f"Start {name}", id=f"start-{name}", compact=True)
                        button.tooltip = what
                        yield button
                yield Static("", id="scenario-status")
                yield Label("Schedule switches", classes="section")
                yield Static("", id="schedule-switches")
            with Vertical(id="scenario-right"):
                yield Label("GAINS NOW", classes="section")
                yield Static("", id="gains-now")
                yield Label("Edit gains (Apply sends SetGains)", classes="section")
                for v in self.vehicles:
                    with Horizontal(classes="gain-row", id=f"gains-{column_id(v)}"):
                        yield Label(f"{v:<6}", classes="gain-vehicle")
                        for term in TERMS:
                            yield Label(f" {term}", classes="gain-label")
                            for ax in "xyz":
                                yield Input(id=f"{term}-{ax}", classes="gain-input", compact=True)
                        yield Button("Apply", id=f"apply-{column_id(v)}", compact=True)
                    yield Static("", classes="gain-status", id=f"status-{column_id(v)}")
        yield Static("", id="schedule")

    def on_mount(self) -> None:
        self.watch(self.app, "snapshot", self._show, init=False)

    def _show(self, snap: Snapshot | None) -> None:
        if not self.display or not self.vehicles:
            return
        schedule_lines = getattr(self.app, "schedule_lines", [])
        self.query_one("#scenario-current", Static).update(scenario_text(snap))
        recent = list(schedule_lines)[-4:]
        self.query_one("#schedule-switches", Static).update(
            Text("\n".join(recent) or "no schedule switch yet", "" if recent else "dim")
        )
        # the schedules in force (none: the one a scenario starts with)
        names = [] if snap is None else [v.schedule.schedule for v in snap.vehicles if v.schedule]
        shown = [s for s in SCHEDULES if s.name in names] or [INTERCEPT_SCHEDULE]
        self.query_one("#schedule", Static).update(Group(*(schedule_table(s, snap) for s in shown)))
        gains = {} if snap is None else snap.gains
        self.query_one("#gains-now", Static).update(gains_table(gains))
        for v in self.vehicles:  # prefill each vehicle's fields once, from the first gains seen
            if v in gains and v not in self._filled:
                self._filled.add(v)
                row = self.query_one(f"#gains-{column_id(v)}", Horizontal)
                for term in TERMS:
                    for i, ax in enumerate("xyz"):
                        if term in gains[v]:
                            row.query_one(f"#{term}-{ax}", Input).value = f"{gains[v][term][i]:g}"

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        bid = event.button.id or ""
        if bid.startswith("start-"):
            self.post_message(Request(StartScenario(bid.removeprefix("start-"))))
        elif bid.startswith("apply-"):
            vehicle = self.vehicles[[f"apply-{column_id(v)}" for v in self.vehicles].index(bid)]
            self.apply_gains(vehicle)

    def apply_gains(self, vehicle: str) -> None:
        row = self.query_one(f"#gains-{column_id(vehicle)}", Horizontal)
        status = self.query_one(f"#status-{column_id(vehicle)}", Static)
        try:
            kp, kd = (
                parse_gains([row.query_one(f"#{t}-{ax}", Input).value for ax in "xyz"])
                for t in TERMS
            )
        except ValueError as e:
            status.update(Text(f"✗ not sent: {e}", "bold red"))
            return
        status.update(Text("sent …", "yellow"))
        self.post_message(Request(SetGains(vehicle, kp, kd)))

    def scenario_result(self, request: StartScenario, ok: bool, message: str) -> None:
        status = self.query_one("#scenario-status", Static)
        if ok:
            status.update(
                Text(f"✓ {request.name} started" + (f": {message}" if message else ""), "green")
            )
        else:
            status.update(Text(f"✗ {request.name} refused: {message}", "bold red"))

    def gains_result(self, request: SetGains, ok: bool, message: str) -> None:
        status = self.query_one(f"#status-{column_id(request.vehicle)}", Static)
        if ok:
            status.update(Text("✓ gains applied" + (f": {message}" if message else ""), "green"))
        else:
            status.update(Text(f"✗ refused by runtime: {message}", "bold red"))
