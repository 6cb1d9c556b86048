"""The C harness's ctypes interface: ``libqlhil.so`` loaded (built on demand) with its
function signatures, and the mirrors of its structs (board map in, counters out).

Layouts must match firmware/hil/qlhil.h; `load` checks the library's ABI number.
"""

from __future__ import annotations

import ctypes as ct

from firmware_emu.hil.board import BoardMap
from firmware_emu.hil.build import build_lib
from firmware_emu.hil.errors import HarnessBuildError

ABI = 2


class BoardStruct(ct.Structure):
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


STAT_NAMES = [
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


class StatsStruct(ct.Structure):
    _fields_ = [(n, ct.c_uint64) for n in STAT_NAMES] + [
        ("uart_baud_fw", ct.c_uint32),
        ("mpu_writes_lost", ct.c_uint32),
        ("wdrf_set_by_harness", ct.c_uint32),
        ("porf_set_by_harness", ct.c_uint32),
        ("resets", ct.c_uint32),
        ("drdy_reads", ct.c_uint32),
        ("drdy_latency_max_cyc", ct.c_uint32),
        ("drdy_latency_sum_cyc", ct.c_uint64),
    ]


D4 = ct.c_double * 4
U64x4 = ct.c_uint64 * 4
D7 = ct.c_double * 7
P = ct.c_void_p
_LIB: ct.CDLL | None = None


def load() -> ct.CDLL:
    global _LIB
    if _LIB is None:
        try:
            lib = ct.CDLL(str(build_lib()))
        except OSError as e:
            raise HarnessBuildError(f"cannot load libqlhil.so: {e}") from e
        u8p, u64p, dp = ct.POINTER(ct.c_uint8), ct.POINTER(ct.c_uint64), ct.POINTER(ct.c_double)
        sig: dict[str, tuple[object, list[object]]] = {
            "qlhil_abi_version": (ct.c_int, []),
            "qlhil_new": (P, [ct.c_char_p, ct.POINTER(BoardStruct), ct.c_char_p, ct.c_size_t]),
            "qlhil_free": (None, [P]),
            "qlhil_cycles": (ct.c_uint64, [P]),
            "qlhil_state": (ct.c_int, [P]),
            "qlhil_run_until": (None, [P, ct.c_uint64]),
            "qlhil_set_sample_si": (None, [P, dp]),
            "qlhil_uart_write": (ct.c_size_t, [P, ct.c_char_p, ct.c_size_t]),
            "qlhil_uart_read": (ct.c_size_t, [P, u8p, ct.c_size_t]),
            "qlhil_uart_pending": (ct.c_size_t, [P]),
            "qlhil_pulses": (None, [P, dp, u64p]),
            "qlhil_leds": (ct.c_uint32, [P]),
            "qlhil_mpu_writes": (ct.c_size_t, [P, ct.c_size_t, u64p, u8p, u8p, ct.c_size_t]),
            "qlhil_resets": (ct.c_size_t, [P, u64p, ct.POINTER(ct.c_int), ct.c_size_t]),
            "qlhil_mpu_reg": (ct.c_uint8, [P, ct.c_uint8]),
            "qlhil_eeprom_write": (ct.c_int, [P, ct.c_uint32, ct.c_char_p, ct.c_size_t]),
            "qlhil_eeprom_read": (ct.c_int, [P, ct.c_uint32, u8p, ct.c_size_t]),
            "qlhil_stats": (None, [P, ct.POINTER(StatsStruct)]),
            "qlhil_log": (ct.c_size_t, [P, ct.c_char_p, ct.c_size_t]),
            "qlhil_step": (ct.c_size_t, [P, ct.c_uint64, dp, u8p, ct.c_size_t, dp]),
        }
        for name, (res, args) in sig.items():
            fn = getattr(lib, name)
            fn.restype = res
            fn.argtypes = args
        if lib.qlhil_abi_version() != ABI:
            raise HarnessBuildError("libqlhil.so ABI differs from firmware_emu/hil/library.py")
        _LIB = lib
    return _LIB


def board_struct(b: BoardMap) -> BoardStruct:
    m = b.mcu
    s = BoardStruct()
    s.abi_version = ABI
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
