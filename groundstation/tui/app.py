"""The operator's app: polls a `RuntimeClient`, routes snapshots down, sends requests up.

Thin on purpose: every panel is a widget in `groundstation.tui.widgets`; this file holds the
bindings, the poll timer, and the routing. `run_tui(client)` is the entry point that
`groundstation --emulate` (and the hardware command) call.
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
from textual.containers import Horizontal
from textual.reactive import reactive
from textual.widgets import Button, Footer, Static

from groundstation.bus import (
    EventRecord,
    RequestResult,
    RuntimeClient,
    SetGains,
    SetTarget,
    Shutdown,
    Snapshot,
    StartScenario,
    UiRequest,
    VehicleAction,
)
from groundstation.tui.bindings import ALWAYS, BINDINGS, NUDGE_M, NUDGE_YAW_DEG, replay_bindings
from groundstation.tui.commands import QuadlinkCommands
from groundstation.tui.messages import ApplyStaged, Request, VehicleSelected, request_text
from groundstation.tui.replay.actions import REPLAY_REFUSAL, ReplayActions, live_only_refusal
from groundstation.tui.replay.controls import ReplayControls
from groundstation.tui.status import status_text
from groundstation.tui.widgets.column import VehicleColumn, column_id
from groundstation.tui.widgets.event_log import EventLog
from groundstation.tui.widgets.help_screen import HelpScreen
from groundstation.tui.widgets.replay_bar import ReplayBar
from groundstation.tui.widgets.scenario_panel import ScenarioPanel


class QuadlinkApp(App[None], inherit_bindings=False):
    """The operator's app. Owns its panels, the poll of `client` and, in a replay, the replay
    keys' `ReplayActions` (handed the replay, the event log and the replay bar's repaint)."""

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
        self.schedule_lines: deque[str] = deque(maxlen=12)
        self.shutdown_sent = False
        self.client_error: str | None = None
        self._last_snapshot_wall: float | None = None
        self._status_plain = ""
        self._started_wall = self.clock()
        # a replay (ReplayClient or alike): replay bar and keys; live-only keys refuse
        self.replay: ReplayControls | None = client if isinstance(client, ReplayControls) else None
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
        self.status_bar = Static("", id="status")
        self.vehicles_box = Horizontal(id="vehicles")
        self.event_log = EventLog(id="log")
        self.scenario_panel = ScenarioPanel(id="scenario")
        with Horizontal(id="topbar"):
            yield self.status_bar
            # for the mouse only: never focusable, so Tab + Enter cannot press KILL by accident
            update = Button("Update set points  u", id="update", variant="primary", compact=True)
            kill = Button("KILL ALL  ctrl+k", id="kill", variant="error", compact=True)
            for button in (update, kill):
                button.can_focus = False
                button.display = self.replay is None  # a replay cannot fly anything
                yield button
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
        have = [c.vehicle for c in self.columns()]
        if have == names:
            return
        box = self.vehicles_box
        await box.remove_children()
        await box.mount_all(VehicleColumn(n) for n in names)
        self.vehicles = list(names)
        if self.selected not in names:
            self.selected = names[0] if names else None
        else:
            self.watch_selected(self.selected)

    def columns(self) -> list[VehicleColumn]:
        return list(self.vehicles_box.query_children(VehicleColumn))

    def column(self, vehicle: str) -> VehicleColumn:
        return self.vehicles_box.query_one(f"#{column_id(vehicle)}", VehicleColumn)

    # ------------------------------------------------------------------ state down
    async def _poll(self) -> None:
        if not self.is_running:  # shutting down: the panels are being removed
            return
        try:
            items = self.client.poll()
        except Exception as e:  # the runtime died: say so once, keep the UI up
            if self.client_error is None:
                self.client_error = f"runtime unreachable: {e!r}"
                self.log_event(None, "error", self.client_error)
            items = []
        last = max((i for i, item in enumerate(items) if isinstance(item, Snapshot)), default=-1)
        for i, item in enumerate(items):
            if isinstance(item, Snapshot):
                if i == last:
                    await self._on_snapshot(item)
                else:  # a backlog: plots take every sample, panels only the newest
                    self._plot_only(item)
            elif isinstance(item, EventRecord):
                self.log_event(item.t, item.level, item.message)
                if item.message.startswith("gain schedule "):  # "gain schedule NAME: a -> b (why)"
                    self.schedule_lines.append(
                        f"{item.t:6.1f} s {item.message.removeprefix('gain schedule ')}"
                    )
            elif isinstance(item, RequestResult):
                self._on_result(item)
        self._show_status()
        self._repaint_replay_bar()

    def _repaint_replay_bar(self) -> None:
        if self.replay_bar is not None:
            self.replay_bar.refresh_from_client()

    async def _on_snapshot(self, snap: Snapshot) -> None:
        self._last_snapshot_wall = self.clock()
        names = [v.name for v in snap.vehicles]
        if names != self.vehicles or not self.columns():
            await self._ensure_columns(names)
        for view in snap.vehicles:
            self.column(view.name).show(snap.t, view)
        log = f"events · log {snap.log_path}" if snap.log_path else "events"
        if self.event_log.border_title != log:
            self.event_log.border_title = log
        self.snapshot = snap

    def _plot_only(self, snap: Snapshot) -> None:
        for view in snap.vehicles:
            if view.name in self.vehicles:
                self.column(view.name).plots.push(snap.t, view)

    def _on_result(self, r: RequestResult) -> None:
        req = r.request
        if isinstance(req, SetTarget) and req.vehicle in self.vehicles:
            self.column(req.vehicle).entry.result(req, r.ok, r.message)
        if isinstance(req, SetGains) and self.scenario_panel.vehicles:
            self.scenario_panel.gains_result(req, r.ok, r.message)
        if isinstance(req, StartScenario) and self.scenario_panel.vehicles:
            self.scenario_panel.scenario_result(req, r.ok, r.message)
        t = None if self.snapshot is None else self.snapshot.t
        if r.ok:
            self.log_event(
                t, "info", f"ok: {request_text(req)}" + (f" ({r.message})" if r.message else "")
            )
        else:
            self.log_event(t, "warning", f"REFUSED {request_text(req)}: {r.message}")

    def watch_selected(self, selected: str | None) -> None:
        for col in self.columns():
            col.set_selected(col.vehicle == selected)
        self._show_status()

    def _show_status(self) -> None:
        now = self.clock()
        silent = None if self._last_snapshot_wall is None else now - self._last_snapshot_wall
        t = status_text(
            self.title, self.snapshot, silent, self.client_error, now - self._started_wall
        )
        if t.plain != self._status_plain:  # fixed-size bar: repaint it, never re-layout
            self._status_plain = t.plain
            self.status_bar.update(t, layout=False)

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
        t = None if self.snapshot is None else self.snapshot.t
        if self.replay is not None:  # never sent: say so here, whatever path it came by
            if not isinstance(request, Shutdown):
                self.log_event(t, "warning", f"REFUSED {request_text(request)}: {REPLAY_REFUSAL}")
            return
        try:
            self.client.send(request)
        except Exception as e:
            self.log_event(t, "error", f"could not send {request_text(request)}: {e!r}")
            return
        self.log_event(t, "op", request_text(request))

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
        if self.selected is None:
            self.log_event(None, "warning", f"{action}: no vehicle yet")
            return
        self.send(VehicleAction(self.selected, action))

    def action_land_all(self) -> None:
        self.send(VehicleAction("*", "land"))

    def action_update_setpoints(self) -> None:
        sent = 0
        for col in self.columns():
            staged = col.entry.collect()
            if isinstance(staged, str):
                col.entry.refuse(staged)
                self.log_event(None, "warning", f"{col.vehicle}: set point not sent: {staged}")
            elif staged is not None:
                col.entry.sent(staged)
                self.send(staged)
                sent += 1
        if sent == 0 and self.columns():
            self.log_event(None, "info", "update set points: nothing new staged")

    def action_next_vehicle(self) -> None:
        if self.vehicles:
            i = self.vehicles.index(self.selected) if self.selected in self.vehicles else -1
            self.selected = self.vehicles[(i + 1) % len(self.vehicles)]

    def action_select(self, index: int) -> None:
        if 0 <= index < len(self.vehicles):
            self.selected = self.vehicles[index]

    def action_nudge(self, axis: str, sign: int) -> None:
        if self.selected is None:
            return
        step = NUDGE_YAW_DEG if axis == "yaw" else NUDGE_M
        self.column(self.selected).entry.nudge(axis, sign * step)

    def action_edit(self, field: str) -> None:
        if self.selected is not None:
            # at once, not `focus()` (deferred): the keys typed right after must find it focused,
            # its text selected so that they replace it (not only when the Focus event is
            # handled: not at all when the field had focus already or the focus came back
            # with the terminal's)
            inp = self.column(self.selected).entry.field(field)
            self.screen.set_focus(inp)
            inp.select_all()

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
        if not self.shutdown_sent:
            self.shutdown_sent = True
            self.send(Shutdown())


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
