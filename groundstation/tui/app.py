"""The operator's app: polls a `RuntimeClient`, routes snapshots down, sends requests up.

Thin on purpose: every panel is a widget in `groundstation.tui.widgets`; the runtime's items
are read in `feed`, requests go up through `uplink`, the live keys act in `live` and the replay
keys in `replay`. This file holds the bindings, the poll timer, and the routing. `run_tui(client)`
is the entry point that `groundstation --emulate` (and the hardware command) call.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

from textual import on
from textual.app import App, ComposeResult
from textual.binding import Binding, BindingsMap, BindingType
from textual.command import Provider
from textual.reactive import reactive
from textual.widgets import Button, Footer

from groundstation.bus import (
    EventRecord,
    RequestResult,
    RuntimeClient,
    SetGains,
    SetTarget,
    Snapshot,
    StartScenario,
    UiRequest,
    VehicleAction,
)
from groundstation.tui.bindings import ALWAYS, BINDINGS, replay_bindings
from groundstation.tui.commands import QuadlinkCommands
from groundstation.tui.feed import RuntimeFeed, latest_snapshot, log_title
from groundstation.tui.live import LiveActions
from groundstation.tui.messages import ApplyStaged, Request, VehicleSelected
from groundstation.tui.replay.actions import ReplayActions, live_only_refusal
from groundstation.tui.replay.controls import ReplayControls
from groundstation.tui.uplink import Uplink
from groundstation.tui.widgets.column import VehicleColumn
from groundstation.tui.widgets.event_log import EventLog
from groundstation.tui.widgets.fleet import VehicleColumns
from groundstation.tui.widgets.help_screen import HelpScreen
from groundstation.tui.widgets.replay_bar import ReplayBar
from groundstation.tui.widgets.scenario_panel import ScenarioPanel
from groundstation.tui.widgets.topbar import TopBar


class QuadlinkApp(App[None], inherit_bindings=False):
    """The operator's app. Owns its panels, the poll of `client` (`RuntimeFeed`), the requests
    up (`Uplink`), the live keys' `LiveActions` and, in a replay, the replay keys'
    `ReplayActions` (handed the replay, the event log and the replay bar's repaint)."""

    CSS_PATH = "quadlink.tcss"
    AUTO_FOCUS = None  # letters are commands; a field takes them only when the operator clicks it
    # ctrl+p: scenarios, replay seeks, theme, screenshot, help; never arming or flying
    ENABLE_COMMAND_PALETTE = True
    COMMANDS: ClassVar[set[type[Provider] | Callable[[], type[Provider]]]] = {QuadlinkCommands}
    BINDINGS: ClassVar[list[BindingType]] = list(BINDINGS)

    snapshot: reactive[Snapshot | None] = reactive(None, always_update=True, init=False)
    selected: reactive[str | None] = reactive(None, init=False)

    def __init__(
        self,
        client: RuntimeClient,
        title: str = "quadlink",
        *,
        poll_interval_s: float = 0.05,
        vehicles: tuple[str, ...] = (),
        clock: Callable[[], float] = time.monotonic,
        faults: Mapping[str, Sequence[str]] | None = None,
    ) -> None:
        super().__init__()
        self.faults = dict(faults or {})  # per vehicle, the emulator's --faults (link panel)
        self.clock = clock  # wall clock for "how long since the runtime spoke" only
        self.client = client
        self.title = title
        self.poll_interval_s = poll_interval_s
        self.vehicles: list[str] = list(vehicles)
        self._started_wall = self.clock()
        # a replay (ReplayClient or alike): replay bar and keys; live-only keys refuse
        self.replay: ReplayControls | None = client if isinstance(client, ReplayControls) else None
        self.feed = RuntimeFeed(client, self.log_event)
        self.uplink = Uplink(
            client, self.log_event, self._runtime_t, replay=self.replay is not None
        )
        self.replay_bar: ReplayBar | None = None  # made in compose, in a replay
        self.replay_actions: ReplayActions | None = (
            None
            if self.replay is None
            else ReplayActions(self.replay, self.log_event, self._repaint_replay_bar)
        )
        self.help_bindings = list(BINDINGS)
        if self.replay is not None:
            self.help_bindings = list(replay_bindings())
            self._bindings = BindingsMap(self.help_bindings)

    # ------------------------------------------------------------------ layout
    def compose(self) -> ComposeResult:
        # references, not queries: `App.query` searches the active screen, which may be a modal
        topbar = TopBar(self.clock, self._started_wall, live=self.replay is None, id="topbar")
        self.status_bar = topbar.status
        self.vehicles_box = VehicleColumns(id="vehicles")
        self.live = LiveActions(self.vehicles_box, self.send, self.log_event)
        self.event_log = EventLog(id="log")
        self.scenario_panel = ScenarioPanel(id="scenario")
        yield topbar
        self.replay_bar = None
        if self.replay is not None:
            self.replay_bar = ReplayBar(self.replay, id="replay-bar")
            yield self.replay_bar
        yield self.vehicles_box
        yield self.scenario_panel
        yield self.event_log
        yield Footer(show_command_palette=False)  # ctrl+p is in the help screen (and README)

    async def on_mount(self) -> None:
        if self.vehicles:
            await self._ensure_columns(self.vehicles)
        self._show_status()
        self.set_interval(self.poll_interval_s, self._poll)

    async def _ensure_columns(self, names: list[str]) -> None:
        if not await self.vehicles_box.ensure(names):
            return
        self.vehicles = list(names)
        if self.selected not in names:
            self.selected = names[0] if names else None
        else:
            self.watch_selected(self.selected)

    def columns(self) -> list[VehicleColumn]:
        return self.vehicles_box.columns()

    def column(self, vehicle: str) -> VehicleColumn:
        return self.vehicles_box.column(vehicle)

    @property
    def schedule_lines(self) -> deque[str]:
        """The recent gain-schedule changes (the scenario panel shows them)."""
        return self.feed.schedule_lines

    @property
    def client_error(self) -> str | None:
        """Why the client failed, once it has (the status bar shows it)."""
        return self.feed.error

    # ------------------------------------------------------------------ state down
    async def _poll(self) -> None:
        if not self.is_running:  # shutting down: the panels are being removed
            return
        items = self.feed.poll()
        last = latest_snapshot(items)
        for i, item in enumerate(items):
            if isinstance(item, Snapshot):
                if i == last:
                    await self._on_snapshot(item)
                else:  # a backlog: plots take every sample, panels only the newest
                    self.vehicles_box.plot(item, self.vehicles)
            elif isinstance(item, EventRecord):
                self.feed.event(item)
            elif isinstance(item, RequestResult):
                self._on_result(item)
        self._show_status()
        self._repaint_replay_bar()

    def _repaint_replay_bar(self) -> None:
        if self.replay_bar is not None:
            self.replay_bar.refresh_from_client()

    async def _on_snapshot(self, snap: Snapshot) -> None:
        self.status_bar.heard()
        names = [v.name for v in snap.vehicles]
        if names != self.vehicles or not self.columns():
            await self._ensure_columns(names)
        self.vehicles_box.show(snap)
        title = log_title(snap)
        if self.event_log.border_title != title:
            self.event_log.border_title = title
        self.snapshot = snap

    def _on_result(self, r: RequestResult) -> None:
        """A result back to the panel that asked, and into the event log."""
        req = r.request
        if isinstance(req, SetTarget) and req.vehicle in self.vehicles:
            self.column(req.vehicle).entry.result(req, r.ok, r.message)
        if isinstance(req, SetGains) and self.scenario_panel.vehicles:
            self.scenario_panel.gains_result(req, r.ok, r.message)
        if isinstance(req, StartScenario) and self.scenario_panel.vehicles:
            self.scenario_panel.scenario_result(req, r.ok, r.message)
        self.feed.result(r, self._runtime_t())

    def _runtime_t(self) -> float | None:
        return None if self.snapshot is None else self.snapshot.t

    def watch_selected(self, selected: str | None) -> None:
        self.vehicles_box.mark_selected(selected)
        self._show_status()

    def _show_status(self) -> None:
        self.status_bar.show(self.title, self.snapshot, self.client_error)

    def log_event(self, t: float | None, level: str, message: str) -> None:
        if self.event_log.is_attached:
            self.event_log.add(t, level, message)

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """Under the help screen only KILL, help and quit act (priority keys reach the app)."""
        if isinstance(self.screen, HelpScreen):
            ids = {b.id for b in BINDINGS if b.action == action}
            return bool(ids & ALWAYS) or action == "help_quit"
        return True

    # ------------------------------------------------------------------ requests up
    def send(self, request: UiRequest) -> None:
        self.uplink.send(request)

    @on(Request)
    def _request(self, message: Request) -> None:
        self.send(message.request)

    @on(VehicleSelected)
    def _selected(self, message: VehicleSelected) -> None:
        self.selected = message.vehicle

    @on(ApplyStaged)
    def _apply_staged(self) -> None:
        self.action_update_setpoints()

    @on(Button.Pressed, "#update")
    def _update_pressed(self) -> None:
        self.action_update_setpoints()

    @on(Button.Pressed, "#kill")
    def _kill_pressed(self) -> None:
        self.action_kill()

    # the replay keys (bound in a replay only: `replay_bindings`)
    def action_replay_toggle(self) -> None:
        if self.replay_actions is not None:
            self.replay_actions.toggle()

    def action_replay_speed(self, factor: float) -> None:
        if self.replay_actions is not None:
            self.replay_actions.speed(factor)

    def action_replay_seek(self, dt: float) -> None:
        if self.replay_actions is not None:
            self.replay_actions.seek(dt)

    def action_replay_next_event(self) -> None:
        if self.replay_actions is not None:
            self.replay_actions.next_event()

    def action_refuse_live(self, binding_id: str) -> None:
        self.log_event(None, "warning", live_only_refusal(binding_id))

    def action_kill(self) -> None:
        self.send(VehicleAction("*", "kill"))

    def action_vehicle(self, action: str) -> None:
        self.live.vehicle(self.selected, action)

    def action_land_all(self) -> None:
        self.send(VehicleAction("*", "land"))

    def action_update_setpoints(self) -> None:
        self.live.update_setpoints()

    def action_next_vehicle(self) -> None:
        if self.vehicles:
            i = self.vehicles.index(self.selected) if self.selected in self.vehicles else -1
            self.selected = self.vehicles[(i + 1) % len(self.vehicles)]

    def action_select(self, index: int) -> None:
        if 0 <= index < len(self.vehicles):
            self.selected = self.vehicles[index]

    def action_nudge(self, axis: str, sign: int) -> None:
        self.live.nudge(self.selected, axis, sign)

    def action_edit(self, field: str) -> None:
        self.live.edit(self.selected, field, self.screen)

    def action_unfocus(self) -> None:
        self.screen.set_focus(None)

    def action_help(self) -> None:
        if isinstance(self.screen, HelpScreen):
            self.pop_screen()
            return
        bindings = [b for b in self.help_bindings if isinstance(b, Binding)]
        self.push_screen(HelpScreen(bindings))

    async def action_scenarios(self) -> None:
        if self.scenario_panel.display:
            self.scenario_panel.close()
        else:
            await self.scenario_panel.open(self.vehicles)
            self.scenario_panel.focus()  # its keys (pick, start) act at once
        self.set_class(self.scenario_panel.display, "-scenarios")

    def run_scenarios_action(self) -> None:
        """The scenario panel's toggle, from the command palette."""
        self.run_worker(self.action_scenarios(), exclusive=True, group="scenario-panel")

    def palette_screenshot(self) -> None:
        """An SVG of the screen in the current directory, named in the event log."""
        path = self.save_screenshot(path=".")
        self.log_event(None, "info", f"screenshot: {path}")

    def log_paths(self) -> list[str]:
        """The logs of this session: the runtime's and, beside it, the emulator's (--emulate)."""
        snap = self.snapshot
        if self.replay is not None or snap is None or not snap.log_path:
            return []
        gs = Path(snap.log_path)
        emu = gs.with_name(f"{gs.stem}-emu{gs.suffix}")
        return [str(gs)] + ([str(emu)] if emu.exists() else [])

    async def action_quit(self) -> None:
        self.send_shutdown()
        self.exit()

    def send_shutdown(self) -> None:
        self.uplink.shutdown()


def run_tui(client: RuntimeClient, title: str = "quadlink", **kw: Any) -> None:
    """Run the operator's TUI on `client` until the operator quits; always sends Shutdown and
    closes the client, even if the app fails. Keywords go to `QuadlinkApp` (poll_interval_s,
    vehicles)."""
    app = QuadlinkApp(client, title=title, **kw)
    try:
        app.run()
    finally:
        try:
            app.send_shutdown()
        finally:
            client.close()
            print_log_paths(app)


def print_log_paths(app: QuadlinkApp, file: Any = None) -> None:
    """On exit: where this session's logs went (nothing in a replay)."""
    paths = app.log_paths()
    if paths:
        print("logs: " + ", ".join(paths), file=file, flush=True)
        print(f"  see them: groundstation log info {paths[0]}; "
              f"groundstation plot {' '.join(paths)} --out run.png", file=file)  # fmt: skip
