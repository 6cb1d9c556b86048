"""One emulated APM 2.6: the firmware ELF on simavr's ATmega2560 with the board around it.

`Chip` loads ``libqlhil.so`` (firmware/hil/, built on demand) through ctypes. The board is
`board.APM26` unless told otherwise; nothing here reads the firmware's own pin header.

What the emulated board does (firmware/hil/qlhil.c has the details):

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
import struct
from collections.abc import Sequence
from pathlib import Path

from firmware_emu.hil.board import APM26, BoardMap
from firmware_emu.hil.build import build_lib
from firmware_emu.hil.errors import FirmwareImageError, HarnessBuildError, HilError

EM_AVR = 83
_ABI = 1
_STATES = ("running", "sleeping", "crashed", "done")
_RESET_CAUSES = {1: "watchdog", 2: "other"}
_MACHINES = {3: "Intel 80386", 40: "ARM", 62: "x86-64", 183: "AArch64", 243: "RISC-V"}

# the raw words handed to set_mpu_sample are for the configuration the firmware is meant to
# write: +-8 g (4096 LSB/g) and +-2000 deg/s (16.4 LSB per deg/s) [MPU-6000 PS, 6.1 / 6.2]
G0 = 9.80665
ACCEL_LSB_PER_G_8G = 4096.0
GYRO_LSB_PER_DPS_2000 = 16.4
TEMP_LSB_PER_C = 340.0
TEMP_OFFSET_C = 36.53


class _Board(ct.Structure):
    _fields_ = [
        ("abi_version", ct.c_uint32),
        ("cpu_hz", ct.c_uint32),
        ("mcu", ct.c_char * 16),
        ("pin_addr", ct.c_uint16 * 12),
        ("spcr", ct.c_uint16),
        ("spsr", ct.c_uint16),
        ("spdr", ct.c_uint16),
        ("mcusr", ct.c_uint16),
        ("ucsra", ct.c_uint16),
        ("ucsrb", ct.c_uint16),
        ("ucsrc", ct.c_uint16),
        ("ubrrl", ct.c_uint16),
        ("ubrrh", ct.c_uint16),
        ("uart_name", ct.c_char),
        ("spi_name", ct.c_char),
        ("mcusr_wdrf_bit", ct.c_uint8),
        ("mcusr_porf_bit", ct.c_uint8),
        ("mpu_cs_port", ct.c_char),
        ("mpu_cs_bit", ct.c_char),
        ("mpu_drdy_port", ct.c_char),
        ("mpu_drdy_bit", ct.c_char),
        ("esc_port", ct.c_char * 4),
        ("esc_bit", ct.c_char * 4),
        ("esc_timer", ct.c_char * 4),
        ("esc_channel", ct.c_uint8 * 4),
        ("esc_tccra", ct.c_uint16 * 4),
        ("led_port", ct.c_char * 3),
        ("led_bit", ct.c_char * 3),
        ("led_active_low", ct.c_uint8),
        ("usb_mux_port", ct.c_char),
        ("usb_mux_bit", ct.c_char),
        ("usb_mux_level", ct.c_uint8),
        ("radio_baud", ct.c_uint32),
        ("mpu_int_pulse_us", ct.c_uint32),
    ]


_STAT_NAMES = [
    "spi_bytes",
    "spi_bytes_to_mpu",
    "spi_bad_mode",
    "spi_write_too_fast",
    "mpu_samples",
    "mpu_reads_burst",
    "mpu_saturated",
    "uart_rx_delivered",
    "uart_rx_dropped_disabled",
    "uart_tx_bytes",
    "uart_garbled",
    "uart_tx_overflow",
    "uart_rx_overflow",
]


class _Stats(ct.Structure):
    _fields_ = [(n, ct.c_uint64) for n in _STAT_NAMES] + [
        ("uart_baud_fw", ct.c_uint32),
        ("mpu_writes_lost", ct.c_uint32),
        ("wdrf_set_by_harness", ct.c_uint32),
        ("porf_set_by_harness", ct.c_uint32),
        ("resets", ct.c_uint32),
    ]


_D4 = ct.c_double * 4
_U64_4 = ct.c_uint64 * 4
_D7 = ct.c_double * 7
_P = ct.c_void_p
_LIB: ct.CDLL | None = None


def _lib() -> ct.CDLL:
    global _LIB
    if _LIB is None:
        try:
            lib = ct.CDLL(str(build_lib()))
        except OSError as e:
            raise HarnessBuildError(f"cannot load libqlhil.so: {e}") from e
        u8p, u64p, dp = ct.POINTER(ct.c_uint8), ct.POINTER(ct.c_uint64), ct.POINTER(ct.c_double)
        sig: dict[str, tuple[object, list[object]]] = {
            "qlhil_abi_version": (ct.c_int, []),
            "qlhil_new": (_P, [ct.c_char_p, ct.POINTER(_Board), ct.c_char_p, ct.c_size_t]),
            "qlhil_free": (None, [_P]),
            "qlhil_cycles": (ct.c_uint64, [_P]),
            "qlhil_state": (ct.c_int, [_P]),
            "qlhil_run_until": (None, [_P, ct.c_uint64]),
            "qlhil_set_sample_si": (None, [_P, dp]),
            "qlhil_uart_write": (ct.c_size_t, [_P, ct.c_char_p, ct.c_size_t]),
            "qlhil_uart_read": (ct.c_size_t, [_P, u8p, ct.c_size_t]),
            "qlhil_uart_pending": (ct.c_size_t, [_P]),
            "qlhil_pulses": (None, [_P, dp, u64p]),
            "qlhil_leds": (ct.c_uint32, [_P]),
            "qlhil_mpu_writes": (ct.c_size_t, [_P, ct.c_size_t, u64p, u8p, u8p, ct.c_size_t]),
            "qlhil_resets": (ct.c_size_t, [_P, u64p, ct.POINTER(ct.c_int), ct.c_size_t]),
            "qlhil_mpu_reg": (ct.c_uint8, [_P, ct.c_uint8]),
            "qlhil_stats": (None, [_P, ct.POINTER(_Stats)]),
            "qlhil_log": (ct.c_size_t, [_P, ct.c_char_p, ct.c_size_t]),
            "qlhil_step": (ct.c_size_t, [_P, ct.c_uint64, dp, u8p, ct.c_size_t, dp]),
        }
        for name, (res, args) in sig.items():
            fn = getattr(lib, name)
            fn.restype = res
            fn.argtypes = args
        if lib.qlhil_abi_version() != _ABI:
            raise HarnessBuildError("libqlhil.so ABI differs from firmware_emu/hil/chip.py")
        _LIB = lib
    return _LIB


def _board_struct(b: BoardMap) -> _Board:
    m = b.mcu
    s = _Board()
    s.abi_version = _ABI
    s.cpu_hz = m.cpu_hz
    s.mcu = m.name.encode()
    for i, letter in enumerate("ABCDEFGHIJKL"):
        s.pin_addr[i] = m.pin_addr.get(letter, 0)
    s.spcr, s.spsr, s.spdr, s.mcusr = m.spcr, m.spsr, m.spdr, m.mcusr
    s.ucsra, s.ucsrb, s.ucsrc, s.ubrrl, s.ubrrh = m.ucsra, m.ucsrb, m.ucsrc, m.ubrrl, m.ubrrh
    s.uart_name, s.spi_name = m.uart_name.encode(), m.spi_name.encode()
    s.mcusr_wdrf_bit, s.mcusr_porf_bit = m.mcusr_wdrf_bit, m.mcusr_porf_bit
    s.mpu_cs_port, s.mpu_cs_bit = b.mpu_cs.port.encode(), bytes([b.mpu_cs.bit])
    s.mpu_drdy_port, s.mpu_drdy_bit = b.mpu_drdy.port.encode(), bytes([b.mpu_drdy.bit])
    s.esc_port = "".join(e.pin.port for e in b.esc).encode()
    s.esc_bit = bytes(e.pin.bit for e in b.esc)
    s.esc_timer = "".join(e.timer for e in b.esc).encode()
    for k, e in enumerate(b.esc):
        s.esc_channel[k] = "ABC".index(e.channel)
        s.esc_tccra[k] = m.tccra[e.timer]
    leds = (b.led_a_red, b.led_b_yellow, b.led_c_blue)
    s.led_port = "".join(p.port for p in leds).encode()
    s.led_bit = bytes(p.bit for p in leds)
    s.led_active_low = int(b.led_active_low)
    s.usb_mux_port, s.usb_mux_bit = b.usb_mux.port.encode(), bytes([b.usb_mux.bit])
    s.usb_mux_level = int(b.usb_connected)
    s.radio_baud = b.radio_baud
    s.mpu_int_pulse_us = b.mpu_int_pulse_us
    return s


# ------------------------------------------------------------------ ELF checks
def _sections(data: bytes, endian: str) -> dict[str, bytes]:
    (shoff,) = struct.unpack_from(endian + "I", data, 32)
    shentsize, shnum, shstrndx = struct.unpack_from(endian + "HHH", data, 46)
    if not shoff or shstrndx >= shnum or shoff + shnum * shentsize > len(data):
        return {}
    hdrs = [
        struct.unpack_from(endian + "IIIIIIIIII", data, shoff + i * shentsize) for i in range(shnum)
    ]
    stroff, strsize = hdrs[shstrndx][4], hdrs[shstrndx][5]
    names = data[stroff : stroff + strsize]
    out = {}
    for h in hdrs:
        name = names[h[0] : names.find(b"\0", h[0])].decode(errors="replace")
        out[name] = data[h[4] : h[4] + h[5]] if h[1] != 8 else b""  # SHT_NOBITS
    return out


def _mmcu_name(sec: bytes) -> str | None:
    """simavr's .mmcu section: (tag u8, length u8, data) records; tag 1 is the name."""
    i = 0
    while i + 2 <= len(sec):
        tag, n = sec[i], sec[i + 1]
        if tag == 1:
            return sec[i + 2 : i + 2 + n].split(b"\0")[0].decode(errors="replace")
        if n == 0:
            break
        i += 2 + n
    return None


def _note_device(sec: bytes, endian: str) -> tuple[str, int] | None:
    """avr-gcc's .note.gnu.avr.deviceinfo: (name, flash size) of the -mmcu device."""
    if len(sec) < 12:
        return None
    namesz, descsz, _type = struct.unpack_from(endian + "III", sec, 0)
    desc = sec[12 + ((namesz + 3) & ~3) :][:descsz]
    if len(desc) < 28:
        return None
    flash_size = struct.unpack_from(endian + "I", desc, 4)[0]
    # the offset table's length in bytes, this length word included (avr-gcc writes 8: one
    # offset, of the device name in the string table that follows)
    n_off = struct.unpack_from(endian + "I", desc, 24)[0] // 4 - 1
    if n_off == 0 or len(desc) < 28 + 4 * n_off:
        return None
    offs = struct.unpack_from(endian + f"{n_off}I", desc, 28)
    strtab = desc[28 + 4 * n_off :]
    name = strtab[offs[0] :].split(b"\0")[0].decode(errors="replace")
    return name, flash_size


def check_elf(path: str | Path, board: BoardMap = APM26) -> Path:
    """Refuse what the board cannot run, saying why; returns the resolved path."""
    p = Path(path)
    if not p.exists():
        raise FirmwareImageError(f"{p}: no such file (build it with make -C firmware firmware)")
    if not p.is_file():
        raise FirmwareImageError(f"{p}: not a file")
    data = p.read_bytes()
    if len(data) < 52 or data[:4] != b"\x7fELF":
        raise FirmwareImageError(f"{p}: not an ELF file (no \\x7fELF magic)")
    endian = "<" if data[5] == 1 else ">"
    (machine,) = struct.unpack_from(endian + "H", data, 18)
    if machine != EM_AVR:
        what = _MACHINES.get(machine, "unknown")
        raise FirmwareImageError(
            f"{p}: not an AVR ELF (e_machine {machine}, {what}; an AVR firmware has {EM_AVR})"
        )
    if data[4] != 1:
        raise FirmwareImageError(f"{p}: an AVR ELF must be 32-bit (ELFCLASS32)")
    mcu = board.mcu
    secs = _sections(data, endian)
    named = _mmcu_name(secs[".mmcu"]) if ".mmcu" in secs else None
    if named is not None:
        if named != mcu.name:
            raise FirmwareImageError(
                f"{p}: built for {named} (.mmcu section), the board has an {mcu.name}"
            )
        return p
    note = _note_device(secs.get(".note.gnu.avr.deviceinfo", b""), endian)
    if note is not None:
        name, flash = note
        if name != mcu.name:
            raise FirmwareImageError(
                f"{p}: built for {name} (avr-gcc -mmcu, .note.gnu.avr.deviceinfo), "
                f"the board has an {mcu.name}"
            )
        if flash != mcu.flash_bytes:
            raise FirmwareImageError(
                f"{p}: device note says {flash} B flash, not {mcu.flash_bytes}"
            )
        return p
    # no MCU marking: the architecture and the image size must fit
    (e_flags,) = struct.unpack_from(endian + "I", data, 36)
    arch = e_flags & 0x7F
    size = sum(len(secs.get(s, b"")) for s in (".text", ".data"))
    vec = len(secs.get(".vectors", b""))
    checked = (
        f"checked: e_flags architecture avr{arch} (an {mcu.name} is avr{mcu.avr_arch}), "
        f"flash image {size} B (the {mcu.name} has {mcu.flash_bytes})"
    )
    if arch != mcu.avr_arch or size > mcu.flash_bytes or vec > 4 * mcu.vectors:
        raise FirmwareImageError(f"{p}: no MCU marking in the ELF and it does not fit: {checked}")
    return p


# ------------------------------------------------------------------ the chip
class Chip:
    """The firmware ELF running on an emulated APM 2.6 (cycle-exact at `cpu_hz`)."""

    def __init__(self, elf: str | Path, *, board: BoardMap = APM26) -> None:
        self.elf = check_elf(elf, board)
        self.board = board
        self.cpu_hz: int = board.mcu.cpu_hz
        self._lib = _lib()
        err = ct.create_string_buffer(512)
        self._board_c = _board_struct(board)
        h = self._lib.qlhil_new(str(self.elf).encode(), ct.byref(self._board_c), err, 512)
        if not h:
            raise FirmwareImageError(f"{self.elf}: {err.value.decode(errors='replace')}")
        self._h: int | None = h
        self._buf = (ct.c_uint8 * 8192)()
        self._w = _D4()
        self._n = _U64_4()
        self._si = _D7()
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
        s = _Stats()
        self._lib.qlhil_stats(self._handle(), ct.byref(s))
        return {f[0]: int(getattr(s, f[0])) for f in _Stats._fields_}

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
