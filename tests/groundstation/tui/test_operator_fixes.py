"""Operator fixes under `App.run_test` + Pilot: the edit keys select the field's text, the
scenario panel and the command palette work from the keyboard alone (never arming or flying),
and the TUI says where its logs went on exit."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from textual.pilot import Pilot
from textual.widgets._input import Selection

from groundstation.bus import SetTarget, StartScenario, VehicleAction
from groundstation.tui.app import QuadlinkApp, print_log_paths
from groundstation.tui.commands import palette_commands
from groundstation.tui.scripted import ScriptedClient, snapshot, view

pytestmark = pytest.mark.asyncio
SIZE = (120, 40)


def _snap(t: float = 1.0, **kw: object) -> object:
    v = view("quad1", position=(0.0, 0.0, 1.0), position_sp=(0.0, 0.0, 1.0), station_mode="hold")
    return snapshot(t, v, view("quad2"), **kw)


async def _settle(pilot: Pilot[None]) -> None:
    app = pilot.app
    assert isinstance(app, QuadlinkApp) and isinstance(app.client, ScriptedClient)
    for _ in range(60):
        if not app.client.queue and app.snapshot is not None:
            break
        await pilot.pause(0.05)
    await pilot.pause(0.1)


async def test_edit_key_selects_the_fields_text_at_once_so_typing_replaces_it() -> None:
    client = ScriptedClient([_snap()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await _settle(pilot)
        inp = app.column("quad1").entry.field("z")
        assert inp.value == "1.00"
        app.action_edit("z")  # the key's action, before any queued event is handled
        assert app.focused is inp
        assert inp.selection == Selection(0, len(inp.value))  # selected now, not on Focus
        await pilot.press(*"1.5", "enter")
        await _settle(pilot)
        assert [r for r in client.requests if isinstance(r, SetTarget)] == [
            SetTarget("quad1", (0.0, 0.0, 1.5), 0.0)
        ]


async def test_scenario_panel_picks_and_starts_a_scenario_from_the_keyboard() -> None:
    client = ScriptedClient([_snap()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await _settle(pilot)
        await pilot.press("s")
        await pilot.pause(0.1)
        panel = app.scenario_panel
        assert panel.display and app.focused is panel
        await pilot.press("enter")  # the first scenario
        await pilot.press("right", "enter")  # the next one
        await _settle(pilot)
        starts = [r for r in client.requests if isinstance(r, StartScenario)]
        assert starts == [StartScenario("static-coupling"), StartScenario("intercept")]
        assert not [r for r in client.requests if isinstance(r, SetTarget)]  # → did not nudge
        await pilot.press("escape")
        assert not panel.display


async def test_command_palette_offers_scenarios_theme_screenshot_never_flying() -> None:
    client = ScriptedClient([_snap()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await _settle(pilot)
        names = [n.lower() for n, _, _ in palette_commands(app)]
        assert any("start scenario intercept" in n for n in names)
        assert any("theme" in n for n in names) and any("screenshot" in n for n in names)
        for word in ("arm", "take", "land", "kill", "set point", "goto", "gains", "quit"):
            assert not any(word in n.split(":")[0] or f" {word}" in n for n in names), word
        await pilot.press("ctrl+p")
        await pilot.pause(0.2)
        await pilot.press(*"start scenario intercept")
        await pilot.pause(0.5)
        await pilot.press("enter")
        await _settle(pilot)
        assert StartScenario("intercept") in client.requests
        assert not [r for r in client.requests if isinstance(r, VehicleAction)]


async def test_replay_palette_offers_seeks_not_scenarios() -> None:
    from groundstation.replay.client import ReplayClient, Timeline

    app = QuadlinkApp(ReplayClient(Timeline([])))
    names = [n for n, _, _ in palette_commands(app)]
    assert any(n.startswith("Replay: seek") for n in names)
    assert not any("scenario" in n.lower() for n in names)


async def test_on_exit_the_tui_prints_where_its_logs_went(tmp_path: Path) -> None:
    gs = tmp_path / "gs-1.mcap"
    (tmp_path / "gs-1-emu.mcap").write_bytes(b"")
    client = ScriptedClient([_snap(log_path=str(gs))])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await _settle(pilot)
        await pilot.press("ctrl+q")
    out = io.StringIO()
    print_log_paths(app, file=out)
    assert f"logs: {gs}, {tmp_path / 'gs-1-emu.mcap'}" in out.getvalue()
