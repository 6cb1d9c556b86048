"""The TUI against one simulated chip: `firmware-emu serve --firmware ELF` on a pty, the runtime
in its own process, driven with Textual's Pilot as an operator would (as test_tui_emulator.py
does with the twin): the ELF's calibration ends, arm, apply a set point, watch it climb and hold,
kill. Then a hang is injected on the chip (the hang ELF: the test ELF plus the -DQL_TEST_HANG
hook, whose radio bytes are written to the vehicle's pty beside the ground station): telemetry
stops, the watchdog resets the chip, and the panel shows "last reset: WATCHDOG".

Every wait has its own condition and timeout; none is a wall-clock total.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
import pytest_asyncio
from textual.pilot import Pilot
from textual.widgets import Input

from groundstation.bus import VehicleView
from groundstation.runtime.emulator import Emulator, EmulatorOptions
from groundstation.runtime.process import RuntimeProcess
from groundstation.tui.app import QuadlinkApp
from tests.support.hil import HANG_MAGIC, hang_elf
from tests.support.tui import screen_text

pytestmark = [pytest.mark.asyncio, pytest.mark.e2e, pytest.mark.slow]
SIZE = (140, 46)


@dataclass
class Rig:
    app: QuadlinkApp
    pilot: Pilot[None]
    emulator: Emulator

    def view(self) -> VehicleView | None:
        if "quad1" not in self.app.vehicles:
            return None
        return self.app.column("quad1").panel.view

    def mode(self) -> str:
        v = self.view()
        return "" if v is None or v.vehicle_mode is None else v.vehicle_mode.upper()

    async def until(self, what: str, pred: Callable[[], bool], timeout: float) -> float:
        t0 = time.monotonic()
        while not pred():
            if time.monotonic() - t0 > timeout:
                raise AssertionError(
                    f"timed out after {timeout} s waiting for {what}; "
                    f"panel: {self.view()}\nemulator: {self.emulator.output[-8:]}"
                )
            await self.pilot.pause(0.05)
        return time.monotonic() - t0


@pytest_asyncio.fixture
async def rig(tmp_path: Path) -> AsyncIterator[Rig]:
    emu = Emulator(EmulatorOptions(vehicles=1, calibration_s=2.0, log=tmp_path / "emu.mcap",
                                   firmware=hang_elf()))  # fmt: skip
    emu.start(timeout=60.0)
    client = RuntimeProcess(emu.runtime_options(tmp_path / "gs.mcap"))
    try:
        app = QuadlinkApp(client, title="quadlink firmware test")
        async with app.run_test(size=SIZE) as pilot:
            yield Rig(app, pilot, emu)
            await pilot.press("ctrl+q")
    finally:
        client.stop()
        emu.close()
        print("\nemulator: " + " | ".join(x for x in emu.output if "late" in x or "stopped" in x))


async def test_operator_flies_one_chip_and_sees_its_watchdog_reset(rig: Rig) -> None:
    app, pilot = rig.app, rig.pilot
    took = await rig.until("first telemetry", lambda: rig.mode() != "", 30)
    first = rig.mode()
    took += await rig.until("the ELF's calibration to end", lambda: rig.mode() == "DISARMED", 20)
    print(f"\nfirst telemetry {first}; disarmed {took:.1f} s after the TUI started")
    text = screen_text(app)
    assert "● connected" in text and "DISARMED" in text and "last reset" not in text

    await pilot.press("a")
    await rig.until("armed", lambda: bool((v := rig.view()) and v.armed), 5)
    await pilot.click("#veh-quad1 #sp-z")
    app.query_one("#veh-quad1 #sp-z", Input).value = ""
    await pilot.press(*"1.0")
    await pilot.press("escape")
    await pilot.press("u")
    entry = app.column("quad1").entry
    await rig.until("set point applied", lambda: "✓ applied" in entry.status_text, 5)

    def err() -> float:
        v = rig.view()
        if v is None or v.position is None:
            return math.inf
        x, y, z = v.position
        return max(abs(z - 1.0), math.hypot(x, y) / 3)  # as test_tui_emulator.py

    climb = await rig.until("climb to (0, 0, 1.0)", lambda: err() < 0.1, 25)
    held = time.monotonic()
    while time.monotonic() - held < 1.0:
        assert err() < 0.15
        await pilot.pause(0.1)
    v = rig.view()
    assert v is not None and v.pulses_us is not None and all(p > 1100 for p in v.pulses_us)
    print(f"climbed to 1 m in {climb:.1f} s and held")

    await pilot.press("ctrl+k")
    took = await rig.until(
        "motors off",
        lambda: bool(
            (v := rig.view()) and v.pulses_us and max(v.pulses_us) <= 1000.0 and not v.armed
        ),
        3,
    )
    assert took < 1.0, f"kill took {took:.2f} s to show"

    # the hang: the hook's bytes into the vehicle's port (its pty), beside the station's writes
    await pilot.pause(1.0)  # on the ground, still
    port = rig.emulator.ptys["quad1"]
    fd = os.open(port, os.O_WRONLY | os.O_NOCTTY)
    try:
        os.write(fd, HANG_MAGIC)
    finally:
        os.close(fd)
    silent = [0.0]

    def reset_shown() -> bool:
        v = rig.view()
        if v is not None and v.link.rx_silent_s is not None:
            silent[0] = max(silent[0], v.link.rx_silent_s)
        return "last reset: WATCHDOG" in screen_text(app)

    took = await rig.until('"last reset: WATCHDOG"', reset_shown, 10)
    print(f"hang injected: telemetry silent up to {silent[0]:.2f} s (as the panel polled it), "
          f"'last reset: WATCHDOG' shown {took:.2f} s after the bytes were written")  # fmt: skip
    assert silent[0] > 0.2  # the 64 ms watchdog, then setup()'s ~0.2 s, before telemetry
    v = rig.view()
    assert v is not None and v.reset_cause == "WATCHDOG" and not v.armed
    assert rig.mode() in ("CALIBRATING", "DISARMED")
    lines = list(app.event_log.lines_plain)
    # the silence first, as link lost (0.3 s without a frame on the open pty), then the reboot
    lost = [i for i, line in enumerate(lines) if "quad1: link lost (no telemetry" in line]
    wdt = [i for i, line in enumerate(lines) if "WATCHDOG" in line.upper()]
    assert lost and wdt and lost[-1] < wdt[-1], lines[-10:]
    assert any("quad1: link up again" in line for line in lines[lost[-1] :]), lines[-10:]
    await rig.until("calibrated again", lambda: rig.mode() == "DISARMED", 10)
    assert "last reset: WATCHDOG" in screen_text(app)  # for the whole boot
