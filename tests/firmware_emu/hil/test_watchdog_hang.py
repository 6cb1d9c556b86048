"""An injected hang on the ELF, reset by the watchdog, the cause in its telemetry (lockstep).

The flight firmware cannot hang on demand, so the hang ELF (``make -C firmware hil-hang-elf``)
is the test ELF plus one hook compiled in only with -DQL_TEST_HANG (quadlink_apm.ino): the radio
bytes "QL-TEST-HANG" make loop() spin for good, interrupts on. Flying, the hook is sent; the
chip must stop completing iterations (no telemetry), the watchdog reset it after its 64 ms
(WDTO_60MS), the ESC pins go undriven (motors off), and the firmware boot again disarmed,
calibrating, its telemetry reporting the reset cause WATCHDOG. The flight ELF has no trace of
the hook (symbol and bytes absent), nor has the short-calibration test ELF.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from firmware_emu.autopilot.types import AutopilotMode
from firmware_emu.hil.vehicle import ChipAutopilot, chip_onboard
from firmware_emu.link.setup import LinkSetup
from firmware_emu.physics.imu import ImuParams
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.sim.link import LockstepLink
from firmware_emu.sim.world import World
from groundstation.protocol.messages import (
    Command,
    CommandAck,
    CommandKind,
    ResetCause,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from tests.support.hil import (
    HANG_MAGIC,
    HANG_SYMBOL,
    TEST_CAL_S,
    flight_elf,
    hang_elf,
    short_cal_elf,
)

pytestmark = pytest.mark.slow

WDT_S = 0.064  # WDTO_60MS: 8K cycles of the 128 kHz watchdog oscillator (board/watchdog.h)


def _off(pulses: tuple[float, ...]) -> bool:
    return all(999.5 <= x < 1001.0 for x in pulses)


def _symbols(elf: Path) -> set[str]:
    out = subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def _image(elf: Path, tmp: Path) -> bytes:
    out = tmp / (elf.parent.name + ".bin")
    subprocess.run(["avr-objcopy", "-O", "binary", str(elf), str(out)], check=True)
    return out.read_bytes()


def test_the_hook_is_in_the_hang_elf_only(tmp_path: Path) -> None:
    hang = hang_elf()
    assert HANG_SYMBOL in _symbols(hang)
    assert HANG_MAGIC in _image(hang, tmp_path)
    for elf in (flight_elf(), short_cal_elf()):
        assert HANG_SYMBOL not in _symbols(elf), elf
        assert not any("hang" in s.lower() for s in _symbols(elf)), elf
        assert HANG_MAGIC not in _image(elf, tmp_path), elf


def test_an_injected_hang_is_reset_by_the_watchdog_and_reported() -> None:
    world = World(rng=np.random.default_rng(5))
    world.add_vehicle("quad1", HORC250, imu_params=ImuParams(),
                      onboard=chip_onboard(hang_elf(), calibration_delay_s=TEST_CAL_S))  # fmt: skip
    v = world.vehicles["quad1"]
    ob = v.onboard
    assert isinstance(ob, ChipAutopilot)
    link = LockstepLink(ob, LinkSetup(), np.random.default_rng(6))
    tlm: list[tuple[float, Telemetry]] = []
    acks: list[CommandAck] = []
    pulses: list[tuple[float, tuple[float, ...]]] = []
    seq = [0]

    def step(stream: bool) -> None:
        t = world.t
        if stream and round(t / 0.005) % 10 == 0:  # 20 Hz set points, as the station
            seq[0] += 1
            link.send(t, Setpoint(0.0, 0.0, 0.0, 1250.0, 0.0, seq[0] & 0xFF))
        for m in link.tick(t):
            (acks.append(m) if isinstance(m, CommandAck) else tlm.append((t, m)))
        world.step()
        pulses.append((world.t, v.pulses_us))

    def until(cond, timeout_s: float, stream: bool = False) -> None:  # type: ignore[no-untyped-def]
        end = world.t + timeout_s
        while not cond():
            assert world.t < end, f"not within {timeout_s} s simulated: {tlm[-3:]}"
            step(stream)

    try:
        until(lambda: ob.status(world.t).mode is AutopilotMode.DISARMED, 10.0)
        assert tlm[-1][1].reset_cause is ResetCause.POWER_ON
        until(lambda: world.t > TEST_CAL_S + 0.7, 1.0, stream=True)
        link.send(world.t, Command(CommandKind.ARM, seq=1))
        until(lambda: any(a.kind is CommandKind.ARM for a in acks), 1.0, stream=True)
        assert acks[-1].accepted
        until(lambda: ob.status(world.t).armed and not _off(v.pulses_us), 1.0, stream=True)
        n_resets = len(ob.chip.resets())  # type: ignore[attr-defined]
        assert n_resets == 0

        # the hook's bytes straight into the radio UART (19200 baud: 12 bytes ~6.3 ms)
        t_inject = world.t
        ob.receive(t_inject, HANG_MAGIC)
        n_tlm = len(tlm)
        until(lambda: bool(ob.chip.resets()), 0.5, stream=True)  # type: ignore[attr-defined]
        ((cycle, cause),) = ob.chip.resets()  # type: ignore[attr-defined]
        t_reset = cycle / 16e6
        assert cause == "watchdog"
        # hung after the 12th byte (~6.3 ms + the next iteration); the watchdog's 64 ms from
        # the last kick: the reset 64-80 ms after the bytes were handed to the UART
        print(f"\nhang injected at {t_inject:.4f} s, watchdog reset at {t_reset:.4f} s "
              f"({1e3 * (t_reset - t_inject):.1f} ms later)")  # fmt: skip
        assert WDT_S <= t_reset - t_inject <= WDT_S + 0.02

        # the motors: the timers kept the last pulses during the hang, none after the reset
        hung = [p for t, p in pulses if t_inject + 0.015 < t <= t_reset]
        assert hung and all(not _off(p) for p in hung)

        # the boot after it: telemetry again, disarmed, calibrating, cause WATCHDOG
        until(lambda: any(t > t_reset for t, _ in tlm[n_tlm:]), 2.0, stream=True)
        t_off = next(t for t, p in pulses if t > t_inject and _off(p))
        print(f"pulses off {1e3 * (t_off - t_reset):.1f} ms after the reset (5 ms periods)")
        assert t_off - t_reset <= 0.0101, (t_off, t_reset)  # the first period wholly after it
        silent = [t for t, _ in tlm[n_tlm:]]
        gap = silent[0] if silent[0] > t_reset else min(t for t in silent if t > t_reset)
        first = next(m for t, m in tlm[n_tlm:] if t > t_reset)
        print(
            f"telemetry silent from {tlm[n_tlm - 1][0]:.3f} s to {gap:.3f} s; first frame "
            f"after the reset: {first.mode.name}, reset cause {first.reset_cause.name}"
        )
        assert first.reset_cause is ResetCause.WATCHDOG
        assert first.mode is VehicleMode.CALIBRATING and not first.armed
        assert all(_off(p) for t, p in pulses if t > t_off)  # set points keep coming: no arming
        # setup() (~0.2 s of MPU delays), the 2 s delay, the 1 s averaging window
        until(lambda: ob.status(world.t).mode is AutopilotMode.DISARMED, TEST_CAL_S + 2.0,
              stream=True)  # fmt: skip
        print(f"disarmed (calibrated) again at {world.t:.3f} s, "
              f"{world.t - t_reset:.3f} s after the reset")  # fmt: skip
        assert tlm[-1][1].reset_cause is ResetCause.WATCHDOG  # for the whole boot
        assert len(ob.chip.resets()) == 1
    finally:
        ob.close()
