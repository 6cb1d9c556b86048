"""The TUI against the real thing: `firmware-emu serve` on ptys, the runtime in its own process.

Driven with Textual's Pilot the way an operator would: wait for the calibration countdown to
end, arm, type a set point and apply it, watch the vehicle climb to it (values read back from
the panel), have a bad set point refused with a message, and kill: the motors stop at once.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
import pytest_asyncio
from rich.text import Text
from textual.pilot import Pilot
from textual.widgets import Input, Static

from groundstation.bus import VehicleView
from groundstation.runtime.emulator import Emulator, EmulatorOptions
from groundstation.runtime.process import RuntimeProcess
from groundstation.tui.app import QuadlinkApp
from tests.support.tui import screen_text

# the TUI flying the real emulator
pytestmark = [pytest.mark.asyncio, pytest.mark.e2e, pytest.mark.slow]
SIZE = (140, 46)


@dataclass
class Rig:
    app: QuadlinkApp
    pilot: Pilot[None]
    client: RuntimeProcess
    emulator: Emulator

    def view(self, vehicle: str = "quad1") -> VehicleView | None:
        """What the vehicle's panel is showing now."""
        if vehicle not in self.app.vehicles:
            return None
        return self.app.column(vehicle).panel.view

    async def until(self, what: str, pred: Callable[[], bool], timeout: float) -> float:
        """Wait (letting the app run) until `pred()`; the seconds it took."""
        t0 = time.monotonic()
        while not pred():
            if time.monotonic() - t0 > timeout:
                v = self.view()
                raise AssertionError(f"timed out after {timeout} s waiting for {what}; panel: {v}")
            await self.pilot.pause(0.05)
        return time.monotonic() - t0

    async def type_field(self, field: str, text: str, vehicle: str = "quad1") -> None:
        await self.pilot.click(f"#veh-{vehicle} #sp-{field}")
        self.app.query_one(f"#veh-{vehicle} #sp-{field}", Input).value = ""
        await self.pilot.press(*text)


@pytest_asyncio.fixture
async def rig(tmp_path: Path) -> AsyncIterator[Rig]:
    emu = Emulator(EmulatorOptions(vehicles=1, calibration_s=1.5, log=tmp_path / "emu.mcap"))
    emu.start()
    client = RuntimeProcess(emu.runtime_options(tmp_path / "gs.mcap"))
    try:
        app = QuadlinkApp(client, title="quadlink test")
        async with app.run_test(size=SIZE) as pilot:
            yield Rig(app, pilot, client, emu)
            await pilot.press("ctrl+q")
    finally:
        client.stop()
        emu.close()


@pytest.mark.timeout(120)
async def test_operator_flies_the_emulator_from_the_tui(rig: Rig) -> None:
    app, pilot = rig.app, rig.pilot

    # calibration (shortened to 1.5 s): the countdown shows, arming waits for it to end
    def mode() -> str:
        v = rig.view()
        return "" if v is None or v.vehicle_mode is None else v.vehicle_mode.upper()

    await rig.until("first telemetry", lambda: mode() != "", 20)
    if mode() == "CALIBRATING":
        assert "calibrating " in screen_text(app) and "LED ● on" in screen_text(app)
    await rig.until("calibration to end", lambda: mode() == "DISARMED", 20)
    text = screen_text(app)
    assert "● connected" in text and "failsafe none" in text and "DISARMED" in text

    await pilot.press("a")
    await rig.until("armed", lambda: bool((v := rig.view()) and v.armed), 5)
    assert "ARMED" in screen_text(app)

    # a non-number is refused here; nothing is sent
    await rig.type_field("z", "1,0")
    await pilot.press("enter")
    entry = app.column("quad1").entry
    assert "'1,0' is not a number" in entry.status_text

    # a set point below the ground is refused by the runtime, with its reason, inline
    await rig.type_field("z", "-1")
    await pilot.press("enter")
    await rig.until("the refusal", lambda: "refused by runtime" in entry.status_text, 5)
    assert "REFUSED set point quad1" in screen_text(app)
    v = rig.view()
    assert v is not None and v.position_sp[2] >= 0.0  # nothing was applied

    # staged, then applied: the vehicle climbs and holds within tolerance
    await rig.type_field("z", "1.0")
    await pilot.press("escape")
    await pilot.pause(0.3)
    v = rig.view()
    assert v is not None and v.position_sp[2] < 0.5  # staged only: not applied yet
    await pilot.press("u")
    await rig.until("set point applied", lambda: "✓ applied" in entry.status_text, 5)

    def err() -> float:
        v = rig.view()
        if v is None or v.position is None:
            return math.inf
        # z tightly; x, y loosely: the PD has no integrator, and the IMU's residual tilt
        # bias after calibration leaves a steady horizontal offset of ~0.1-0.2 m
        x, y, z = v.position
        return max(abs(z - 1.0), math.hypot(x, y) / 3)

    await rig.until("climb to (0, 0, 1.0)", lambda: err() < 0.1, 25)
    held = time.monotonic()
    while time.monotonic() - held < 1.0:  # and stays there
        assert err() < 0.15
        await pilot.pause(0.1)
    v = rig.view()
    assert v is not None and v.position is not None and v.pulses_us is not None
    assert all(p > 1100 for p in v.pulses_us)  # flying
    text = screen_text(app)
    assert "station goto" in text and re.search(r"set point +\S+ +\S+ +1\.00", text), text

    # scenarios and gains, live: the runtime's gains prefill the fields; a new kp is applied
    # in flight and comes back in the next snapshot; a scenario it cannot run says why
    await pilot.press("s")
    kp_z = app.query_one("#gains-veh-quad1 #kp-z", Input)
    await rig.until("gains prefilled", lambda: kp_z.value != "", 3)
    snap = app.snapshot
    assert snap is not None and float(kp_z.value) == pytest.approx(snap.gains["quad1"]["kp"][2])
    await pilot.click("#gains-veh-quad1 #kp-x")
    app.query_one("#gains-veh-quad1 #kp-x", Input).value = "1.25"
    await pilot.click("#apply-veh-quad1")
    await rig.until(
        "new gains in the snapshot",
        lambda: (s := app.snapshot) is not None and s.gains["quad1"]["kp"][0] == 1.25,
        3,
    )
    assert "✓ gains applied" in screen_text(app)
    await pilot.click("#start-intercept")
    status = app.query_one("#scenario-status", Static)

    def answer() -> str:
        c = status.content
        return c.plain if isinstance(c, Text) else str(c)

    await rig.until("the runtime's answer", lambda: answer() != "", 3)
    # one vehicle, no coupling pair: refused with the runtime's reason and how to get one
    assert answer().startswith("✗ intercept refused: "), answer()
    assert "needs a coupling pair" in answer() and "--pair" in answer()
    await pilot.press("escape", "s")
    assert err() < 0.3  # still flying

    # kill: no confirmation; motors to ≤ 1000 µs and disarmed as soon as the panel can show it
    await pilot.press("ctrl+k")
    took = await rig.until(
        "motors off",
        lambda: bool(
            (v := rig.view()) and v.pulses_us and max(v.pulses_us) <= 1000.0 and not v.armed
        ),
        3,
    )
    assert took < 1.0, f"kill took {took:.2f} s to show"
    text = screen_text(app)
    assert "KILL ALL" in text and "DISARMED" in text and "1000  1000  1000  1000" in text
    assert any(">>  KILL ALL" in line for line in app.event_log.lines_plain)
