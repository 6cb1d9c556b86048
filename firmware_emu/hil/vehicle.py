"""The flight ELF under simavr where the firmware twin would be: `ChipAutopilot`.

It fits the two seams the twin uses (firmware_emu.sim.world):

- `Onboard` (the world's LL step): `ll_begin(t, dt, state, accel)` turns the truth into an
  MPU-6000 reading (`hil.imu.MpuModel`, the twin's IMU errors and draws), sets it on the chip
  and runs the chip to the period's end cycle, ``round((t + dt − t_boot) · 16 MHz)``: simulated
  time is AVR cycles at exactly 16 MHz, locked to the world's ``t``. `ll_end()` returns the ESC
  pulse widths the chip produced in the period (an output that produced no pulse in it, a chip
  that crashed or a watchdog reset that left the pins as inputs, reads ``pulse_off``: an ESC
  without signal stops its motor). With ``threaded`` the run happens on the chip's own thread
  between `ll_begin` and `ll_end` (simavr runs in C without the GIL), so two vehicles' chips run
  in parallel; the result does not depend on it.
- `VehicleComms` (`LockstepLink`, the serve loop): `receive` writes the uplink bytes into the
  radio UART (the chip paces them at its baud rate), `outgoing` returns what the chip
  transmitted since the last call.

Its `status` comes from the chip's own telemetry (decoded with groundstation.protocol from the
bytes it transmits, before the radio), never from the twin: mode, LED, calibration, arming,
failsafe, attitude, rates, pulses, last set point. What telemetry does not carry (the rate-loop
integrators, the loop count) reads 0.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np

from firmware_emu.autopilot.comms import FirmwareConfig
from firmware_emu.autopilot.params import AutopilotParams
from firmware_emu.autopilot.types import AutopilotMode, AutopilotStatus, FailsafeStage
from firmware_emu.hil.errors import HilError
from firmware_emu.hil.imu import MpuModel
from firmware_emu.physics.imu import Imu, ImuSample
from groundstation.protocol.codecs import codec_for
from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.messages import Telemetry

DEFAULT_CALIBRATION_S = 40.0  # the flight ELF's (the thesis's); a test ELF's is shorter


class ChipLike(Protocol):
    """The part of `firmware_emu.hil.chip.Chip` this module uses."""

    cpu_hz: int

    @property
    def cycles(self) -> int: ...
    @property
    def state(self) -> str: ...
    def run_until(self, cycle: int) -> None: ...
    def set_mpu_sample_si(
        self, accel_mps2: Sequence[float], gyro_rad_s: Sequence[float], temp_c: float
    ) -> None: ...
    def eeprom_write(self, address: int, data: bytes) -> None: ...
    def uart_write(self, data: bytes) -> None: ...
    def uart_read(self) -> bytes: ...
    def pulses_us(self) -> tuple[float, float, float, float]: ...
    def pulse_counts(self) -> tuple[int, int, int, int]: ...
    def close(self) -> None: ...


class _Worker:
    """One thread that runs one chip to a cycle on request (start → wait)."""

    def __init__(self, name: str) -> None:
        self._go = threading.Condition()
        self._job: Callable[[], None] | None = None
        self._busy = False
        self._error: BaseException | None = None
        self._stop = False
        self._thread = threading.Thread(target=self._loop, name=f"chip-{name}", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            with self._go:
                while self._job is None and not self._stop:
                    self._go.wait()
                if self._stop:
                    return
                job = self._job
            assert job is not None
            try:
                job()
            except BaseException as e:  # handed to the waiting thread
                self._error = e
            with self._go:
                self._job = None
                self._busy = False
                self._go.notify_all()

    def start(self, job: Callable[[], None]) -> None:
        with self._go:
            self._job = job
            self._busy = True
            self._go.notify_all()

    def wait(self) -> None:
        with self._go:
            while self._busy:
                self._go.wait()
        if self._error is not None:
            e, self._error = self._error, None
            raise e

    def close(self) -> None:
        with self._go:
            self._stop = True
            self._go.notify_all()
        self._thread.join(timeout=5.0)


class ChipAutopilot:
    """One vehicle's flight ELF on a simulated chip: an `Onboard` and its `VehicleComms`."""

    def __init__(
        self,
        chip: ChipLike,
        mpu: MpuModel,
        t_boot: float = 0.0,
        *,
        name: str = "quad",
        pulse_off_us: float = 1000.0,
        calibration_delay_s: float = DEFAULT_CALIBRATION_S,
        threaded: bool = False,
    ) -> None:
        self.chip = chip
        self.mpu = mpu
        self.name = name
        self.t_boot = float(t_boot)
        self.last_imu: ImuSample | None = None
        self.pulse_off_us = float(pulse_off_us)
        self._calibration_delay_s = float(calibration_delay_s)
        self._decoder = codec_for("v2", "ground").decoder
        self.last_telemetry: Telemetry | None = None
        self.telemetry_frames = 0
        self._counts = chip.pulse_counts()
        self._pulses: tuple[float, ...] = (self.pulse_off_us,) * 4
        self._worker = _Worker(name) if threaded else None
        self._end_cycle = 0
        self._running = False
        self._closed = False

    # -- Onboard -----------------------------------------------------------------------------
    @property
    def calibration_delay_s(self) -> float:
        return self._calibration_delay_s

    def cycle_at(self, t: float) -> int:
        """The chip's cycle at world time ``t`` [s] (cycle 0 = power-on at ``t_boot``)."""
        return round((t - self.t_boot) * self.chip.cpu_hz)

    def ll_begin(self, t: float, dt: float, state: np.ndarray, accel: np.ndarray) -> None:
        m = self.mpu.measure(t, state, accel)
        self.last_imu = m.imu
        self.chip.set_mpu_sample_si(m.accel_mps2, m.gyro_rad_s, m.temp_c)
        self._end_cycle = self.cycle_at(t + dt)
        self._running = True
        if self._worker is not None:
            self._worker.start(self._run)
        else:
            self._run()

    def _run(self) -> None:
        self.chip.run_until(self._end_cycle)

    def ll_end(self) -> Sequence[float]:
        if self._running:
            if self._worker is not None:
                self._worker.wait()
            self._running = False
            self._pulses = self._read_pulses()
        return self._pulses

    def _read_pulses(self) -> tuple[float, ...]:
        counts = self.chip.pulse_counts()
        widths = self.chip.pulses_us()
        off = self.pulse_off_us
        alive = self.chip.state in ("running", "sleeping")
        out = tuple(
            w if alive and c != c0 and math.isfinite(w) else off
            for w, c, c0 in zip(widths, counts, self._counts, strict=True)
        )
        self._counts = counts
        return out

    def status(self, t: float) -> AutopilotStatus:
        """What the chip's last telemetry frame said (calibrating before the first)."""
        m = self.last_telemetry
        if m is None:
            off = (self.pulse_off_us,) * 4
            left = max(0.0, self._calibration_delay_s - (t - self.t_boot))
            return AutopilotStatus(AutopilotMode.CALIBRATING, True, left, False,
                                   FailsafeStage.NONE, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), off,
                                   (0.0, 0.0, 0.0), None, None, 0, 0, 0, 0)  # fmt: skip
        return AutopilotStatus(
            mode=AutopilotMode[m.mode.name],
            led_on=m.led_on,
            calibration_remaining_s=m.calibration_remaining_s,
            armed=m.armed,
            failsafe_stage=FailsafeStage[m.failsafe.name],
            attitude=m.attitude,
            rates=m.rates,
            pulses_us=m.pulses_us,
            integrators_us=(0.0, 0.0, 0.0),  # not in telemetry
            last_seq=m.last_seq,
            last_seq_t=m.last_seq_t,
            setpoints_accepted=m.frames_good,
            setpoints_rejected=m.frames_bad,
            unknown_messages=0,
            loop_count=0,  # not in telemetry (its loop rate is)
        )

    def comms(self, config: FirmwareConfig) -> ChipAutopilot:
        if config.protocol != "v2":
            raise HilError(f"the flight ELF speaks protocol v2, not {config.protocol}")
        return self

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._worker is not None:
            if self._running:
                self._worker.wait()
            self._worker.close()
        self.chip.close()

    # -- VehicleComms ------------------------------------------------------------------------
    def receive(self, t: float, data: bytes) -> bytes:
        """Uplink bytes into the radio UART (paced by the chip at its baud rate)."""
        if data:
            self.chip.uart_write(data)
        return b""

    def outgoing(self, t: float) -> bytes:
        """What the chip transmitted since the last call; its telemetry updates `status`."""
        out = self.chip.uart_read()
        if out:
            assert self._decoder is not None
            for msg in self._decoder.feed(out):
                if isinstance(msg, Telemetry):
                    self.last_telemetry = msg
                    self.telemetry_frames += 1
        return out

    @property
    def counters(self) -> ParserCounters:
        """The vehicle's parser counters as its telemetry reports them (16-bit, wrapping)."""
        m = self.last_telemetry
        if m is None:
            return ParserCounters()
        # frames_bad: rejections of any kind, counted under bad_crc (telemetry has the sum)
        return ParserCounters(
            frames_ok=m.frames_good, bytes_skipped=m.bytes_skipped, bad_crc=m.frames_bad
        )


def open_chip(elf: Path) -> ChipLike:
    """A powered-on chip running ``elf``; `HilError` if it cannot be (missing, not AVR, wrong
    MCU)."""
    from firmware_emu.hil.chip import Chip

    return Chip(Path(elf))


def check_elf(elf: Path) -> None:
    """Refuse (`HilError`, a message for the operator) an ELF the chip cannot run, and a
    harness that cannot be built, before anything starts."""
    from firmware_emu.hil.build import build_lib
    from firmware_emu.hil.elf import check_elf as check_image

    check_image(Path(elf))
    build_lib()


ChipFactory = Callable[[str, Imu, AutopilotParams, float], ChipAutopilot]


def chip_onboard(
    elf: Path,
    *,
    threaded: bool = False,
    calibration_delay_s: float = DEFAULT_CALIBRATION_S,
    eeprom: Mapping[str, bytes] | None = None,
) -> ChipFactory:
    """A `World.add_vehicle(onboard=...)` factory: each vehicle its own chip running ``elf``.
    ``eeprom``: per vehicle, the bytes its EEPROM holds from address 0 before it boots (its
    radio key record, `groundstation.keys.eeprom_image`), as a programmer would leave them."""
    images = dict(eeprom or {})

    def make(name: str, imu: Imu, params: AutopilotParams, t_boot: float) -> ChipAutopilot:
        chip = open_chip(elf)
        if name in images:
            chip.eeprom_write(0, images[name])
        return ChipAutopilot(
            chip,
            MpuModel(imu),
            t_boot,
            name=name,
            pulse_off_us=params.pulse_off_us,
            calibration_delay_s=calibration_delay_s,
            threaded=threaded,
        )

    return make
