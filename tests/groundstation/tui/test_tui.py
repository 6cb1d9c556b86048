"""The operator TUI under `App.run_test` + Pilot, fed by a scripted in-process RuntimeClient.

The client is the UI's input, so scripting it is legitimate here: these tests check what the
screen shows for given snapshots and which requests the operator's keys and clicks send.
The same app against a real runtime and emulator is in tests/system/test_tui_emulator.py.
"""

from __future__ import annotations

import math
import re
import time

import pytest
from textual.pilot import Pilot
from textual.widgets import Input

from groundstation.bus import (
    EventRecord,
    RequestResult,
    ScheduleView,
    SetGains,
    SetTarget,
    Shutdown,
    Snapshot,
    StartScenario,
    UiRequest,
    VehicleAction,
)
from groundstation.tui.app import QuadlinkApp
from groundstation.tui.scripted import ScriptedClient, link, snapshot, view
from groundstation.tui.widgets.plots import BrailleChart
from groundstation.tui.widgets.setpoint import SetpointEntry
from groundstation.tui.widgets.vehicle_panel import vehicle_text
from tests.support.tui import screen_text, settle

pytestmark = pytest.mark.asyncio
SIZE = (120, 40)


def two(t: float = 1.0, **kw1: object) -> Snapshot:
    return snapshot(t, view("quad1", **kw1), view("quad2", link=link(url="/dev/pts/8")))


def entry(app: QuadlinkApp, vehicle: str) -> SetpointEntry:
    return app.column(vehicle).entry


async def type_field(pilot: Pilot[None], vehicle: str, field: str, text: str) -> None:
    await pilot.click(f"#veh-{vehicle} #sp-{field}")
    inp = pilot.app.query_one(f"#veh-{vehicle} #sp-{field}", Input)
    inp.value = ""
    await pilot.press(*text)


def targets(client: ScriptedClient) -> list[SetTarget]:
    return [r for r in client.requests if isinstance(r, SetTarget)]


def actions(client: ScriptedClient) -> list[VehicleAction]:
    return [r for r in client.requests if isinstance(r, VehicleAction)]


async def test_panels_show_link_vehicle_and_flight_in_ui_units() -> None:
    v1 = view(
        "quad1",
        vehicle_mode="ARMED",
        armed=True,
        station_mode="goto",
        position=(0.1, -0.2, 0.95),
        position_sp=(0.0, 0.0, 1.0),
        attitude_cmd=(math.radians(5.0), math.radians(-2.5), 0.0),
        attitude_reported=(math.radians(4.0), math.radians(-2.0), math.radians(1.0)),
        pulses_us=(1510.0, 1490.0, 1505.0, 1495.0),
        link=link(latency_p50_s=0.0123, latency_p99_s=0.0456, bad_frames=3, vehicle_bad_frames=2),
    )
    v2 = view(
        "quad2",
        vehicle_mode="CALIBRATING",
        led_on=True,
        calibration_remaining_s=3.2,
        failsafe="LEVEL_DESCEND",
        link=link(
            url="/dev/pts/8",
            state="lost",
            tx_bytes_per_s=4608.0,
            rx_silent_s=2.5,
            last_error="port vanished: [Errno 5] Input/output error",
        ),
        setpoints_sent=False,
        station_mode="land",
        position=(0.5, 0.0, 0.8),
        position_sp=(0.5, 0.0, 0.0),
        reference_position=(0.5, 0.0, 0.6),
    )
    snap = snapshot(2.0, v1, v2, scenario="intercept", hl_overruns=3, log_path="logs/gs-1.mcap")
    client = ScriptedClient([snap])
    # a frozen wall clock: on a loaded machine the settle can outlast the 1 s no-data alarm,
    # which (rightly) takes the front of the header; that alarm has its own test
    app = QuadlinkApp(client, clock=lambda: 100.0)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        text = screen_text(app)
        # link: port, state, frames/s both ways, bad frames both sides, latency, byte budget
        assert "/dev/pts/7" in text and "● connected" in text
        assert "rx  10.0  tx  20.0" in text
        assert "bad stn 3 veh 2" in text
        assert "p50  12.3 p99  45.6 ms" in text
        assert "8%  rx  320 tx  440 of 5760" in text  # 440 / 5760 of the budget
        assert "80%" in text  # quad2: 4608 / 5760
        # vehicle: mode, LED and countdown, failsafe loud, station mode
        assert "ARMED" in text and "station goto" in text
        assert "data age telemetry 0.1 s  mocap 0.0 s" in text
        assert "LED ● on" in text and "calibrating 3.2 s" in text
        assert "FAILSAFE LEVEL_DESCEND" in text and "LINK LOST" in text
        # flight: position vs set point, attitude in degrees, pulses
        assert "0.10   -0.20    0.95" in text
        assert "5.0    -2.5" in text and "4.0    -2.0    1.0" in text
        assert "1510  1490  1505  1495" in text
        assert "scenario intercept" in text and "overruns 3" in text
        assert "rx silent 2.5 s" in text and "port vanished: [Errno 5]" in text
        assert "NOT SENT" in text and "tracking     0.50    0.00    0.60" in text
        assert "events · log logs/gs-1.mcap" in text
        assert app.column("quad2").panel.has_class("-failsafe", "-lost")
        assert app.column("quad1").panel.has_class("-armed", "-selected")
        svg = app.export_screenshot()
        assert "KILL" in svg and "quad2" in svg


async def test_the_vehicle_section_shows_a_reset_that_was_not_a_power_up() -> None:
    v1 = view("quad1", reset_cause="WATCHDOG")
    v2 = view("quad2", link=link(url="/dev/pts/8"), reset_cause="POWER_ON")
    app = QuadlinkApp(ScriptedClient([snapshot(1.0, v1, v2)]), clock=lambda: 100.0)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        text = screen_text(app)
        assert text.count("last reset: ") == 1 and "last reset: WATCHDOG" in text
    t = vehicle_text(view(reset_cause="BROWN_OUT"))
    assert "last reset: BROWN-OUT" in t.plain
    assert any(
        t.plain[sp.start : sp.end] == "BROWN-OUT" and sp.style == "bold red" for sp in t.spans
    )
    assert "last reset" not in vehicle_text(view()).plain  # no telemetry cause: nothing


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_set_point_is_staged_until_update_then_sent_in_si() -> None:
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert app.query_one("#veh-quad1 #sp-z", Input).value == "0.00"  # follows the applied
        await type_field(pilot, "quad1", "z", "1.5")
        await type_field(pilot, "quad1", "yaw", "90")
        await pilot.press("escape")
        await settle(pilot)
        assert targets(client) == []  # staged only
        assert "staged: u (Update set points) or Enter applies" in screen_text(app)
        await pilot.press("u")
        await settle(pilot)
        (sent,) = targets(client)
        assert sent.vehicle == "quad1" and sent.position == (0.0, 0.0, 1.5)
        assert sent.yaw == pytest.approx(math.pi / 2)
        assert "✓ applied" in entry(app, "quad1").status_text
        # quad2 had nothing staged: nothing sent for it
        await pilot.press("u")
        await settle(pilot)
        assert len(targets(client)) == 1


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_update_button_and_enter_apply_both_vehicles_staged() -> None:
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await type_field(pilot, "quad1", "x", "0.5")
        await type_field(pilot, "quad2", "z", "0.8")
        await pilot.click("#update")
        await settle(pilot)
        assert {(t.vehicle, t.position) for t in targets(client)} == {
            ("quad1", (0.5, 0.0, 0.0)),
            ("quad2", (0.0, 0.0, 0.8)),
        }
        await type_field(pilot, "quad2", "y", "-0.3")
        await pilot.press("enter")
        await settle(pilot)
        assert targets(client)[-1] == SetTarget("quad2", (0.0, -0.3, 0.8), 0.0)
        assert app.focused is None  # Enter also leaves the field


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_non_number_refused_locally_with_message() -> None:
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await type_field(pilot, "quad1", "x", "1..2")
        await type_field(pilot, "quad1", "z", "abc")  # letters type into a field: no commands
        await pilot.press("escape", "u")
        await settle(pilot)
        assert targets(client) == [] and actions(client) == []
        status = entry(app, "quad1").status_text
        assert "not sent" in status and "'1..2' is not a number" in status
        assert "z: 'abc' is not a number" in status
        assert app.query_one("#veh-quad1 #sp-x", Input).has_class("-bad")
        assert "x: '1..2' is not a number" in screen_text(app)


async def test_runtime_refusal_shown_inline_and_kept_staged() -> None:
    def respond(r: UiRequest) -> RequestResult:
        if isinstance(r, SetTarget) and r.position[2] < 0:
            return RequestResult(r, False, "altitude must be >= 0 m")
        return RequestResult(r, True)

    client = ScriptedClient([two()], respond=respond)
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await type_field(pilot, "quad1", "z", "-1")
        await pilot.press("enter")
        await settle(pilot)
        assert "refused by runtime: altitude must be >= 0 m" in entry(app, "quad1").status_text
        assert "REFUSED set point quad1" in screen_text(app)  # and in the event log
        assert entry(app, "quad1").dirty  # still staged, so the operator can fix it
        client.push(two(t=2.0))
        await settle(pilot)
        assert app.query_one("#veh-quad1 #sp-z", Input).value == "-1"  # not overwritten


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_keyboard_nudges_move_the_selected_vehicles_staged_set_point() -> None:
    client = ScriptedClient([two(position_sp=(1.0, 2.0, 1.0))])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("right", "right", "right", "down", "pageup", "plus", "]")
        await settle(pilot)
        assert targets(client) == []
        await pilot.press("u")
        await settle(pilot)
        (t1,) = targets(client)
        assert t1.vehicle == "quad1"
        assert t1.position == pytest.approx((1.3, 1.9, 1.2))
        assert math.degrees(t1.yaw) == pytest.approx(5.0)
        await pilot.press("v", "minus", "minus", "u")  # quad2 now; z can't go below 0
        await settle(pilot)
        assert targets(client)[-1] == SetTarget("quad2", (0.0, 0.0, 0.0), 0.0)


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_actions_go_to_the_selected_vehicle_and_switch_vehicle() -> None:
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("a", "h", "l")
        await pilot.press("v")
        assert app.selected == "quad2"
        assert "▶ quad2 ◀" in screen_text(app)
        await pilot.press("d", "c", "i", "L", "1", "a")
        await settle(pilot)
        assert [(a.vehicle, a.action) for a in actions(client)] == [
            ("quad1", "arm"),
            ("quad1", "hold"),
            ("quad1", "land"),
            ("quad2", "disarm"),
            ("quad2", "calibrate"),
            ("quad2", "idle"),
            ("*", "land"),
            ("quad1", "arm"),
        ]
        assert "arm quad1" in screen_text(app)  # the operator's actions are logged


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_kill_needs_no_confirmation_and_works_from_a_field_and_a_modal() -> None:
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("k")
        assert actions(client) == [VehicleAction("*", "kill")]
        await pilot.click("#veh-quad1 #sp-x")
        await pilot.press("k")  # a letter in a field is text, not a command ...
        assert len(actions(client)) == 1
        await pilot.press("ctrl+k")  # ... but ctrl+k kills from anywhere
        assert actions(client)[-1] == VehicleAction("*", "kill")
        await pilot.press("escape", "s")
        assert app.scenario_panel.display
        await pilot.click("#gains-veh-quad1 #kp-x")
        await pilot.press("ctrl+k")  # from a gain field
        await pilot.press("escape", "s", "question_mark")
        assert app.screen.id == "help"
        await pilot.press("ctrl+k")
        await pilot.press("escape")
        await pilot.click("#kill")
        await settle(pilot)
        assert actions(client) == [VehicleAction("*", "kill")] * 5
        assert "KILL ALL" in screen_text(app)


async def test_footer_and_help_screen_list_the_bindings_with_ids() -> None:
    app = QuadlinkApp(ScriptedClient([two()]))
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        footer = screen_text(app).splitlines()[-1]
        for label in ("^k KILL ALL", "a Arm", "d Disarm", "h Hold", "l Land", "u Update set"):
            assert label in footer
        assert "v Vehicle" in footer and "s Scenarios" in footer and "? Help" in footer
        assert "xyzr Edit" in footer and "^q Quit" in footer
        await pilot.press("question_mark")
        text = screen_text(app)
        for bid in ("kill", "arm", "disarm", "hold", "land", "update-setpoints", "switch-vehicle"):
            assert f" {bid} " in text
        assert "nudge-x-plus" in text and "staged x + 0.1 m" in text
        assert "KILLS EVERY MOTOR" in text
        await pilot.press("escape")
        assert app.screen.id != "help"


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_scenario_screen_starts_scenarios_and_edits_gains_live() -> None:
    gains = {"quad1": {"kp": (1.0, 1.0, 2.0), "kd": (1.5, 1.5, 2.5)}}

    def respond(r: UiRequest) -> RequestResult:
        if isinstance(r, SetGains) and r.kp[0] > 50:
            return RequestResult(r, False, "kp x above the schedule's limit")
        return RequestResult(r, True)

    client = ScriptedClient([snapshot(1.0, view("quad1"), gains=gains)], respond=respond)
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("s")
        await settle(pilot)
        box = "#gains-veh-quad1"
        assert app.query_one(f"{box} #kp-z", Input).value == "2"  # prefilled
        await pilot.click("#start-intercept")
        await settle(pilot)
        assert client.requests[-1] == StartScenario("intercept")
        assert "no coupling pair: start with --pair" in screen_text(app)
        stage = ScheduleView(
            "intercept", "pursuit", 2, ("launch", "reacquire", "pursuit", "dock"), 1.25,
            (4.0, 4.0, 2.0), (3.0, 3.0, 2.5), "2 s in stage",
        )  # fmt: skip
        client.push(
            EventRecord(3.0, "info", "gain schedule intercept: launch -> steady (20 s in stage)"),
            snapshot(
                3.1,
                view("quad1", schedule=stage, station_mode="intercept"),
                scenario="intercept",
                scenario_status="intercept: intercept 2.1 s",
                pair=("quad1", "quad2"),
                gains={"quad1": {"kp": (4.0, 4.0, 2.0), "kd": (3.0, 3.0, 2.5)}},
            ),
        )
        await settle(pilot)
        text = screen_text(app)
        assert "Scenario now: intercept: intercept 2.1 s" in text
        assert "pair: quad1 (upper) above quad2 (lower)" in text
        assert "launch -> steady" in text
        assert "4.000" in text  # live gains table follows the snapshot
        # the schedule's stages, the one in force marked with who is in it and for how long
        assert "schedule intercept" in text and "schedule joint" not in text  # the one in force
        assert re.search(r"▶ +pursuit \(quad1 1\.[23]s\) +2,2,2 +1\.7,1\.7,2\.4", text), text
        assert "intercept:pursuit 1.2 s" in text or "intercept:pursuit 1.3 s" in text
        inp = app.query_one(f"{box} #kp-x", Input)
        inp.value = "-1"
        await pilot.click("#apply-veh-quad1")
        await settle(pilot)
        assert not any(isinstance(r, SetGains) for r in client.requests)
        assert "gains must be finite and ≥ 0" in screen_text(app)
        inp.value = "3"
        await pilot.click("#apply-veh-quad1")
        await settle(pilot)
        assert client.requests[-1] == SetGains("quad1", (3.0, 1.0, 2.0), (1.5, 1.5, 2.5))
        assert "✓ gains applied" in screen_text(app)
        inp.value = "99"
        await pilot.click("#apply-veh-quad1")
        await settle(pilot)
        assert "refused by runtime: kp x above the schedule's limit" in screen_text(app)


async def test_fields_follow_applied_set_point_until_the_operator_stages() -> None:
    client = ScriptedClient([two(position_sp=(0.0, 0.0, 1.0))])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        z = app.query_one("#veh-quad1 #sp-z", Input)
        assert z.value == "1.00"
        client.push(two(t=2.0, position_sp=(0.0, 0.0, 0.0), station_mode="land"))
        await settle(pilot)
        assert z.value == "0.00" and not entry(app, "quad1").dirty


async def test_a_set_point_that_races_the_mount_is_shown_once_the_fields_exist() -> None:
    """A snapshot can reach a column before its fields are composed (seen in CI: NoMatches
    '#sp-x' killed the app); the entry keeps the set point and shows it after mounting."""
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        late = SetpointEntry("quad9")
        late.set_applied((0.5, -0.25, 1.25), math.radians(90.0))  # before it has any field
        await app.column("quad1").mount(late)
        await pilot.pause(0.1)
        assert [late.field(f).value for f in ("x", "y", "z", "yaw")] == [
            "0.50",
            "-0.25",
            "1.25",
            "90.0",
        ]


async def test_quit_sends_shutdown_once() -> None:
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("ctrl+q")
    assert [r for r in client.requests if isinstance(r, Shutdown)] == [Shutdown()]
    app.send_shutdown()
    assert client.requests.count(Shutdown()) == 1


async def test_silent_runtime_and_dead_client_are_loud(monkeypatch: pytest.MonkeyPatch) -> None:
    now = [1000.0]
    client = ScriptedClient([two()])
    app = QuadlinkApp(client, clock=lambda: now[0])
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert "NO DATA FROM RUNTIME" not in screen_text(app)
        now[0] += 2.5  # the runtime says nothing for 2.5 s
        await pilot.pause(0.15)
        assert "NO DATA FROM RUNTIME 2.5 s" in screen_text(app)
        client.push(two(t=3.5))
        await settle(pilot)
        assert "NO DATA FROM RUNTIME" not in screen_text(app)

        def broken() -> list[object]:
            raise BrokenPipeError("runtime gone")

        monkeypatch.setattr(client, "poll", broken)
        await settle(pilot)
        assert "runtime unreachable: BrokenPipeError('runtime gone')" in screen_text(app)


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_plots_are_bounded_and_redraw_at_most_10_hz() -> None:
    client = ScriptedClient()
    app = QuadlinkApp(client, poll_interval_s=0.02)
    async with app.run_test(size=SIZE) as pilot:
        client.push(*(two(t=k * 0.01, position=(0.0, 0.0, k * 1e-3)) for k in range(2000)))
        await settle(pilot, 0.1)
        charts = list(app.column("quad1").query(BrailleChart))
        assert len(charts) == 3 and all(len(c.ts) <= 600 for c in charts)
        before = charts[2].redraws
        t0 = time.monotonic()
        for k in range(50):  # a snapshot every 20 ms: five times the redraw cap
            client.push(two(t=20 + k * 0.02, position=(0.0, 0.0, 1.0)))
            await pilot.pause(0.02)
        elapsed = time.monotonic() - t0
        redraws = charts[2].redraws - before
        assert 3 <= redraws <= 10 * elapsed + 2, (redraws, elapsed)


async def test_in_idle_the_fields_follow_the_vehicle_so_z_alone_climbs_in_place() -> None:
    parked = view("quad2", station_mode="idle", position=(0.02, 1.5, -0.01), yaw=0.1)
    client = ScriptedClient([snapshot(1.0, view("quad1"), parked)])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        e = entry(app, "quad2")
        assert [e.field(f).value for f in ("x", "y", "z", "yaw")] == ["0.02", "1.50", "0.00", "5.7"]
        await pilot.press("2", *["plus"] * 10, "u")
        await settle(pilot)
        (t,) = targets(client)
        assert t.vehicle == "quad2" and t.position == pytest.approx((0.02, 1.5, 1.0))


@pytest.mark.slow  # > 2 s of Textual pilot time
async def test_edit_key_puts_the_keyboard_in_the_selected_vehicles_fields() -> None:
    client = ScriptedClient([two()])
    app = QuadlinkApp(client)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("2", "e")
        assert app.focused is entry(app, "quad2").field("x")
        await pilot.press("escape", "r")
        assert app.focused is entry(app, "quad2").field("yaw")
        await pilot.press("escape", "z", *"0.7", "enter")  # select-on-focus: typing replaces
        await settle(pilot)
        assert targets(client) == [SetTarget("quad2", (0.0, 0.0, 0.7), 0.0)]
        assert app.focused is None


async def test_the_tracking_row_shows_a_ramp_or_aim_but_not_the_idle_default() -> None:
    """In idle the station tracks nothing: its reference is a default (the origin), which the
    demo showed as a bogus "tracking 0 0 0" under a parked vehicle's set point."""
    from groundstation.tui.widgets.vehicle_panel import flight_text

    kw = {"position_sp": (0.0, 1.5, 0.0), "reference_position": (0.0, 0.0, 0.0)}
    assert "tracking" not in flight_text(view("quad2", station_mode="idle", **kw)).plain
    landing = flight_text(view("quad2", station_mode="land", **kw)).plain
    assert "tracking     0.00    0.00    0.00" in landing
