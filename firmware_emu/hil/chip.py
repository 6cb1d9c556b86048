"""One emulated APM 2.6: the firmware ELF on simavr's ATmega2560 with the board around it.

`Chip` loads ``libqlhil.so`` (firmware/hil/, built on demand) through ctypes. The board is
`board.APM26` unless told otherwise; nothing here reads the firmware's own pin header.

What the emulated board does (firmware/hil/: mpu6000.c, spi.c, esc.c, uart.c, qlhil.c):

- **MPU-6000 on SPI0** (CS, DRDY from `BoardMap`): the datasheet's register file and reset
  values, WHO_AM_I 0x68, PWR_MGMT_1 device reset and sleep (asleep: no samples, data registers
  read 0), SMPLRT_DIV and CONFIG (gyro output 8 kHz with the DLPF off, 1 kHz on), the
  GYRO/ACCEL full scales (a sample is given in SI and converted with the configured FS_SEL /
  AFS_SEL, saturating as the chip does), INT_PIN_CFG (level, latch, clear on any read),
  INT_ENABLE, INT_STATUS (cleared on read), burst reads and writes with auto-increment, read
  bit 0x80, SPI mode 0/3 MSB first only. Data-ready every (1 + SMPLRT_DIV) / output-rate s in
  AVR cycles; the sample set by `set_mpu_sample*` is what the data registers hold from the
  next data-ready on (a burst read in progress finishes on the previous sample). SPI bytes take
  8 SCK periods of the configured SPI clock (simavr 1.6's own SPI takes 100 us a byte).
- **ESC outputs OUT1..OUT4**: high-pulse widths timed from the pins' level, computed as the
  ATmega2560 does (DDR clear: undriven; COMnx set: the timer's compare output, simavr's
  TIMER_IRQ_OUT_COMP, which it drives in fast PWM; else PORTx) at each pin and compare IRQ,
  to the AVR cycle. Measured from edges, not from OCR/TOP.
- **Radio UART (USART0)**: transmitted bytes are collected; received bytes are delivered one
  frame time apart at the rate and frame format the firmware configured (UBRR, U2X, UCSRnC),
  and only with RXEN set. If that rate is more than 3 % off the radio's (19200), every byte
  either way is garbled (dropped, counted in `stats()["uart_garbled"]`). The USB mux sense pin
  reads low (no USB): the telemetry port is connected.
- **LEDs** from PORTA/DDRA (active low; an undriven pin is off). **Resets**: simavr's watchdog
  resets the chip and sets WDRF itself (simavr 1.6 `avr_watchdog_reset`); the harness checks
  MCUSR after each watchdog reset and sets WDRF if missing (`stats()["wdrf_set_by_harness"]`,
  0 with this simavr). The board's parts (MPU-6000) are not reset with the MCU.
- A crashed or finished core (simavr ``cpu_Crashed`` / ``cpu_Done``) runs no more code; its
  cycle counter still follows `run_until` (time passes for a dead board), `state` says why.
"""

from __future__ import annotations

import contextlib
import ctypes as ct
import math
from collections.abc import Sequence
from pathlib import Path

from firmware_emu.hil import library
from firmware_emu.hil.board import APM26, BoardMap
from firmware_emu.hil.elf import check_elf
from firmware_emu.hil.errors import FirmwareImageError, HilError

_STATES = ("running", "sleeping", "crashed", "done")
_RESET_CAUSES = {1: "watchdog", 2: "other"}

# the raw words handed to set_mpu_sample are for the configuration the firmware is meant to
# write: +-8 g (4096 LSB/g) and +-2000 deg/s (16.4 LSB per deg/s) [MPU-6000 PS, 6.1 / 6.2]
G0 = 9.80665
ACCEL_LSB_PER_G_8G = 4096.0
GYRO_LSB_PER_DPS_2000 = 16.4
TEMP_LSB_PER_C = 340.0
TEMP_OFFSET_C = 36.53


# ------------------------------------------------------------------ the chip
class Chip:
    """The firmware ELF running on an emulated APM 2.6 (cycle-exact at `cpu_hz`)."""

    def __init__(self, elf: str | Path, *, board: BoardMap = APM26) -> None:
        self.elf = check_elf(elf, board)
        self.board = board
        self.cpu_hz: int = board.mcu.cpu_hz
        self._lib = library.load()
        err = ct.create_string_buffer(512)
        self._board_c = library.board_struct(board)
        h = self._lib.qlhil_new(str(self.elf).encode(), ct.byref(self._board_c), err, 512)
        if not h:
            raise FirmwareImageError(f"{self.elf}: {err.value.decode(errors='replace')}")
        self._h: int | None = h
        self._buf = (ct.c_uint8 * 8192)()
        self._w = library.D4()
        self._n = library.U64x4()
        self._si = library.D7()
        self._writes: list[tuple[int, int, int]] = []

    # ---- time
    def _handle(self) -> int:
        if self._h is None:
            raise HilError("the chip is closed")
        return self._h

    @property
    def cycles(self) -> int:
        """AVR cycles since power-on."""
        return int(self._lib.qlhil_cycles(self._handle()))

    def run_until(self, cycle: int) -> None:
        """Run the CPU until `cycles` >= `cycle` (never raises on what the firmware does)."""
        self._lib.qlhil_run_until(self._handle(), cycle)

    @property
    def state(self) -> str:
        """ "running" | "sleeping" | "crashed" | "done"."""
        return _STATES[self._lib.qlhil_state(self._handle())]

    # ---- IMU
    def set_mpu_sample_si(
        self, accel_mps2: Sequence[float], gyro_rad_s: Sequence[float], temp_c: float = 25.0
    ) -> None:
        """Specific force [m/s²] and rate [rad/s] in the MPU-6000's sensor frame, die
        temperature [°C]: converted with the full scales the firmware configured, from the next
        data-ready on."""
        si = self._si
        si[0], si[1], si[2] = accel_mps2
        si[3] = temp_c
        si[4], si[5], si[6] = gyro_rad_s
        self._lib.qlhil_set_sample_si(self._handle(), si)

    def set_mpu_sample(self, raw: Sequence[int]) -> None:
        """7 int16 words ax ay az temp gx gy gz (sensor frame) as a chip configured to ±8 g and
        ±2000 °/s returns them; another configured range reads the same physical sample."""
        if len(raw) != 7:
            raise HilError(f"an MPU-6000 sample is 7 words, got {len(raw)}")
        a = [w / ACCEL_LSB_PER_G_8G * G0 for w in raw[:3]]
        g = [math.radians(w / GYRO_LSB_PER_DPS_2000) for w in raw[4:]]
        self.set_mpu_sample_si(a, g, raw[3] / TEMP_LSB_PER_C + TEMP_OFFSET_C)

    def mpu_writes(self) -> list[tuple[int, int, int]]:
        """(cycle, register, value) of every register write over SPI since power-on."""
        h = self._handle()
        start = len(self._writes)
        while True:
            cap = 1024
            cyc, reg, val = (ct.c_uint64 * cap)(), (ct.c_uint8 * cap)(), (ct.c_uint8 * cap)()
            total = self._lib.qlhil_mpu_writes(h, start, cyc, reg, val, cap)
            n = min(cap, total - start)
            self._writes += [(int(cyc[i]), int(reg[i]), int(val[i])) for i in range(n)]
            start += n
            if start >= total:
                return list(self._writes)

    def mpu_register(self, reg: int) -> int:
        """The MPU-6000 model's register file (as stored; no read side effects)."""
        return int(self._lib.qlhil_mpu_reg(self._handle(), reg))

    # ---- EEPROM
    def eeprom_write(self, address: int, data: bytes) -> None:
        """Bytes into the chip's EEPROM at ``address``, as a programmer writes them (avrdude
        ``-U eeprom:w``); the firmware sees them when it reads (its key record: at boot, so
        write before the first step). `HilError` if they do not fit the MCU's EEPROM."""
        h = self._handle()
        if not data or self._lib.qlhil_eeprom_write(h, address, bytes(data), len(data)):
            raise HilError(
                f"EEPROM write of {len(data)} bytes at {address:#x}: outside the "
                f"{self.board.mcu.name}'s EEPROM"
            )

    def eeprom_read(self, address: int, n: int) -> bytes:
        """``n`` bytes of the chip's EEPROM from ``address`` (`HilError` if out of range)."""
        buf = (ct.c_uint8 * max(n, 1))()
        if n <= 0 or self._lib.qlhil_eeprom_read(self._handle(), address, buf, n):
            raise HilError(f"EEPROM read of {n} bytes at {address:#x}: out of range")
        return bytes(buf[:n])

    # ---- UART
    def uart_write(self, data: bytes) -> None:
        """Bytes into the radio UART's RX, one frame time apart at the configured baud rate."""
        n = self._lib.qlhil_uart_write(self._handle(), bytes(data), len(data))
        if n != len(data):
            raise HilError(f"radio RX queue full: {len(data) - n} bytes not queued")

    def uart_read(self) -> bytes:
        """Bytes the firmware transmitted since the last call."""
        h, out = self._handle(), bytearray()
        while True:
            n = self._lib.qlhil_uart_read(h, self._buf, len(self._buf))
            out += bytes(self._buf[:n])
            if n < len(self._buf):
                return bytes(out)

    # ---- outputs
    def pulses_us(self) -> tuple[float, float, float, float]:
        """Last complete high-pulse width on OUT1..OUT4 [µs], nan before the first."""
        self._lib.qlhil_pulses(self._handle(), self._w, self._n)
        w = self._w
        return (w[0], w[1], w[2], w[3])

    def pulse_counts(self) -> tuple[int, int, int, int]:
        """Complete pulses seen per output since power-on."""
        self._lib.qlhil_pulses(self._handle(), self._w, self._n)
        n = self._n
        return (int(n[0]), int(n[1]), int(n[2]), int(n[3]))

    def leds(self) -> dict[str, bool]:
        m = self._lib.qlhil_leds(self._handle())
        return {"a_red": bool(m & 1), "b_yellow": bool(m & 2), "c_blue": bool(m & 4)}

    def resets(self) -> list[tuple[int, str]]:
        """(cycle, cause) of each reset after power-on: "watchdog" (or "other")."""
        cyc, cause = (ct.c_uint64 * 64)(), (ct.c_int * 64)()
        n = min(64, self._lib.qlhil_resets(self._handle(), cyc, cause, 64))
        return [(int(cyc[i]), _RESET_CAUSES.get(cause[i], "other")) for i in range(n)]

    def stats(self) -> dict[str, int]:
        """Harness counters: SPI bytes and mode errors, samples, UART bytes, drops, resets."""
        s = library.StatsStruct()
        self._lib.qlhil_stats(self._handle(), ct.byref(s))
        return {f[0]: int(getattr(s, f[0])) for f in library.StatsStruct._fields_}

    def log(self) -> str:
        """simavr's recent warnings and errors for this chip."""
        buf = ct.create_string_buffer(4096)
        n = self._lib.qlhil_log(self._handle(), buf, 4096)
        return buf.raw[:n].decode(errors="replace")

    # ---- lockstep
    def step(
        self, until_cycle: int, sample_si: Sequence[float] | None = None
    ) -> tuple[tuple[float, float, float, float], bytes]:
        """One call per lockstep step: set the sample (7 floats ax ay az [m/s²], temp [°C],
        gx gy gz [rad/s]; None keeps the last), run until `until_cycle`, return the pulses
        (as `pulses_us`) and the bytes transmitted since the last read."""
        h = self._handle()
        si = None
        if sample_si is not None:
            si = self._si
            si[0], si[1], si[2], si[3], si[4], si[5], si[6] = sample_si
        n = self._lib.qlhil_step(h, until_cycle, si, self._buf, len(self._buf), self._w)
        data = bytes(self._buf[:n])
        if n == len(self._buf):
            data += self.uart_read()
        w = self._w
        return (w[0], w[1], w[2], w[3]), data

    def close(self) -> None:
        if self._h is not None:
            self._lib.qlhil_free(self._h)
            self._h = None

    def __enter__(self) -> Chip:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):  # interpreter shutdown
            self.close()
