"""A coupling scenario from the TUI against the real emulator (`serve --couple quad1:quad2`).

The operator opens the scenario panel, sees the pair, starts static-coupling with the button,
watches the gain schedule advance (the stage in force marked), retunes the stage in force
live, and sees the vehicles couple and the stack land, all in the panels.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from rich.text import Text
from textual.widgets import Input, Static

from groundstation.bus import SetTarget, Snapshot, VehicleAction, VehicleView
from groundstation.runtime.emulator import Emulator, EmulatorOptions
from groundstation.runtime.process import RuntimeProcess
from groundstation.scenarios.catalogue import DOCK
from groundstation.scenarios.pair import PairConfig
from groundstation.tui.app import QuadlinkApp
from tests.support.tui import screen_text

# a coupling flight from the TUI in real time (~30 s)
pytestmark = [pytest.mark.asyncio, pytest.mark.e2e, pytest.mark.slow]
SIZE = (150, 56)


def plain(w: Static) -> str:
    c = w.content
    return c.plain if isinstance(c, Text) else str(c)


@pytest.mark.timeout(200)
async def test_operator_runs_static_coupling_from_the_tui(tmp_path: Path) -> None:
    emu = Emulator(
        EmulatorOptions(
            vehicles=2, calibration_s=3.0, log=tmp_path / "emu.mcap", couple="quad1:quad2"
        )
    )
    emu.start()
    pair = PairConfig.parse("quad1:quad2")
    client = RuntimeProcess(emu.runtime_options(tmp_path / "gs.mcap", pair=pair))
    try:
        app = QuadlinkApp(client, title="quadlink coupling test")
        async with app.run_test(size=SIZE) as pilot:

            def view(v: str) -> VehicleView | None:
                return app.column(v).panel.view if v in app.vehicles else None

            def state() -> str:
                # what the operator would see, for the failure message
                views = {v: view(v) for v in app.vehicles}
                modes = {
                    v: (w.station_mode, w.vehicle_mode, w.armed, w.failsafe, w.position)
                    for v, w in views.items()
                    if w is not None
                }
                status = app.query("#scenario-status")
                answer = plain(status.first(Static)) if status else ""
                return (
                    f"views {modes}; modes seen {seen}; scenario {answer!r}; "
                    f"schedule {list(app.schedule_lines)}"
                )

            async def until(what: str, pred: Callable[[], bool], timeout: float) -> None:
                t0 = time.monotonic()
                while not pred():
                    if time.monotonic() - t0 > timeout:
                        raise AssertionError(f"timed out waiting for {what}: {state()}")
                    await pilot.pause(0.05)

            def err(v: str, target: tuple[float, float, float]) -> float:
                w = view(v)
                if w is None or w.position is None:
                    return math.inf
                return math.dist(w.position, target)

            def calibrated(v: str) -> bool:
                w = view(v)
                return w is not None and (w.vehicle_mode or "").upper() == "DISARMED"

            # every station mode each vehicle's panel was handed, and the screen drawn after each
            # snapshot in which a vehicle was coupled (the first few)
            seen: dict[str, list[str]] = {"quad1": [], "quad2": []}
            coupled_screens: list[str] = []
            stages: list[str] = []  # quad1's schedule stages, in the order they came
            dock_screens: list[str] = []  # the screens drawn while quad1 docked (the first few)

            def record(snap: Snapshot | None) -> None:
                if snap is None:
                    return
                for w in snap.vehicles:
                    if w.name in seen and (not seen[w.name] or seen[w.name][-1] != w.station_mode):
                        seen[w.name].append(w.station_mode)
                if len(coupled_screens) < 40 and any(
                    w.station_mode == "coupled" for w in snap.vehicles
                ):
                    app.call_after_refresh(lambda: coupled_screens.append(screen_text(app)))
                up = next((w for w in snap.vehicles if w.name == "quad1"), None)
                if up is not None and up.schedule is not None:
                    if not stages or stages[-1] != up.schedule.stage:
                        stages.append(up.schedule.stage)
                    if up.schedule.stage == "dock" and len(dock_screens) < 40:
                        app.call_after_refresh(lambda: dock_screens.append(screen_text(app)))

            app.watch(app, "snapshot", record, init=False)

            await until("both calibrated", lambda: calibrated("quad1") and calibrated("quad2"), 30)
            client.send(VehicleAction("*", "arm"))
            await until("armed", lambda: all((w := view(v)) and w.armed for v in app.vehicles), 15)
            lo_sp, up_sp = (0.0, 1.5, 1.0), (-1.0, 1.5, 1.95)
            client.send(SetTarget("quad2", lo_sp))
            client.send(SetTarget("quad1", up_sp))
            await until("both hovering", lambda: max(err("quad2", lo_sp), err("quad1", up_sp))
                        < 0.1, 30)  # fmt: skip
            await pilot.pause(1.5)

            await pilot.press("s")
            await until("the pair shown", lambda: "pair: quad1 (upper) above quad2" in
                        screen_text(app), 15)  # fmt: skip
            await pilot.click("#start-static-coupling")
            status = app.query_one("#scenario-status", Static)

            def answer() -> str:
                return plain(status)

            await until("the runtime's answer", lambda: answer() != "", 15)
            assert answer().startswith("✓ static-coupling started"), answer()

            # the stages from the snapshots' history and the screens drawn from them: on a loaded
            # machine the dock stage can be over (coupled, even landed) before this line runs
            await until("the docking stage", lambda: "dock" in stages, 30)

            def shows(*parts: str) -> Callable[[], bool]:
                return lambda: all(p in screen_text(app) for p in parts)

            def dock_drawn(text: str) -> bool:
                return all(p in text for p in ("schedule intercept", "▶", "intercept:dock"))

            # the panel redraws on the next snapshot (≤ 0.1 s); the switches as events arrive
            await until("the dock stage drawn", lambda: any(map(dock_drawn, dock_screens)), 15)
            await until("the switches listed", lambda: {"launch -> reacquire", "pursuit -> dock"}
                        <= {p for line in app.schedule_lines for p in ("launch -> reacquire",
                            "pursuit -> dock") if p in line}, 15)  # fmt: skip
            # live retune of the stage in force: the dock gains with kd z raised a little
            row = app.query_one("#gains-veh-quad1")
            for term, vals in (("kp", DOCK.kp), ("kd", (*DOCK.kd[:2], 3.3))):
                for ax, val in zip("xyz", vals, strict=True):
                    row.query_one(f"#{term}-{ax}", Input).value = f"{val:g}"
            gain_status = app.query_one("#status-veh-quad1", Static)

            def gain_answer() -> str:
                return plain(gain_status)

            # a click can land while a loaded machine is still laying the panel out (the panel
            # redraws on every snapshot): click again until the press registers (applying the
            # same gains twice is harmless), each try bounded on its own
            for _ in range(5):
                await pilot.click("#apply-veh-quad1")
                try:
                    await until("the Apply press", lambda: gain_answer() != "", 3)
                    break
                except AssertionError:
                    continue
            await until("the Apply press", lambda: gain_answer() != "", 3)
            await until("the runtime's answer", lambda: gain_answer().startswith("✓"), 15)
            # the runtime's ✓ above is the check that the gains were applied. Which stage they
            # retuned depends on when the press registered (dock, the joint schedule's first
            # stage after coupling, or, in the instant between the two schedules, none, with
            # no retune line): so a retune line, when there is one, names a stage
            retunes = [line for line in app.schedule_lines if "retuned" in line]
            assert all("stage " in line for line in retunes), retunes

            # the coupled phase is seen in the snapshots' history and the screens drawn from them:
            # on a loaded machine the retune above can take long enough for the stack to have
            # coupled, flown its joint schedule and landed before this line runs
            await until("coupled", lambda: "coupled" in seen["quad1"] and "coupled" in
                        seen["quad2"], 45)  # fmt: skip

            def coupling_drawn(text: str) -> bool:
                # the joint schedule drawn in whichever stage is in force by then (moderate for
                # its first >= 4 s; a loaded machine may draw it later, in aggressive)
                return (
                    "station coupled" in text
                    and "static-coupling: coupled" in text
                    and ("joint:moderate" in text or "joint:aggressive" in text)
                )

            await until("coupling drawn", lambda: any(map(coupling_drawn, coupled_screens)), 15)

            await until("the stack landed", lambda: all((w := view(v)) and w.station_mode ==
                        "idle" for v in app.vehicles), 40)  # fmt: skip
            await until("disarmed", lambda: all((w := view(v)) and w.armed is False
                        for v in app.vehicles), 15)  # fmt: skip
            lo = view("quad2")
            assert lo is not None and lo.position is not None and lo.position[2] < 0.05
            await until("done drawn", shows("static-coupling: done"), 15)
            await pilot.press("ctrl+q")
    finally:
        client.stop()
        emu.close()
