"""Building and loading the host library (``make -C firmware host``).

`make` runs the firmware Makefile under a file lock (pytest-xdist workers share the build
tree), `build` brings the library up to date and returns its path, `Core` loads it with every
entry point's argument types declared and checks the struct layouts, `core()` is the
process-wide instance the wrappers use.
"""

from __future__ import annotations

import ctypes as ct
import subprocess
from collections.abc import Sequence
from pathlib import Path

from qlcore.structs import MAX_ROTORS, Counters, Params, Status

FIRMWARE = Path(__file__).resolve().parents[2]
LIB = FIRMWARE / "build" / "host" / "libquadlink_core.so"

_FP = ct.POINTER(ct.c_float)
_U8P = ct.POINTER(ct.c_uint8)
_I32P = ct.POINTER(ct.c_int32)


def make(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    """``make -C firmware ARGS`` under the build tree's file lock (one implementation, the board
    emulator's: `firmware_emu.hil.build.make`); RuntimeError with make's output on failure."""
    from firmware_emu.hil.build import make as locked_make
    from firmware_emu.hil.errors import HarnessBuildError

    try:
        return locked_make(*args, firmware=FIRMWARE, check=check)
    except HarnessBuildError as e:
        raise RuntimeError(str(e)) from None


def build() -> Path:
    """Build (or bring up to date) the host library; returns its path."""
    make("host")
    return LIB


class Core:
    """The loaded library with its argument types declared."""

    def __init__(self, path: Path | None = None) -> None:
        lib = ct.CDLL(str(path or build()))
        self.lib = lib
        sig = {
            "ql_host_msg_words": (ct.c_int, []),
            "ql_host_max_rotors": (ct.c_int, []),
            "ql_host_sizeof": (ct.c_size_t, [ct.c_int]),
            "ql_host_v2_init": (None, [ct.c_void_p, ct.c_uint32]),
            "ql_host_v2_feed": (ct.c_int, [ct.c_void_p, ct.c_char_p, ct.c_size_t, _I32P, ct.c_int]),
            "ql_host_v2_flush": (ct.c_int, [ct.c_void_p, _I32P, ct.c_int]),
            "ql_host_v2_counters": (None, [ct.c_void_p, ct.POINTER(Counters)]),
            "ql_host_v2_pending": (ct.c_int, [ct.c_void_p]),
            "ql_host_v1_init": (None, [ct.c_void_p]),
            "ql_host_v1_feed": (ct.c_int, [ct.c_void_p, ct.c_char_p, ct.c_size_t, _I32P, ct.c_int]),
            "ql_host_v1_flush": (ct.c_int, [ct.c_void_p, _I32P, ct.c_int]),
            "ql_host_v1_counters": (None, [ct.c_void_p, ct.POINTER(Counters)]),
            "ql_host_v1_pending": (ct.c_int, [ct.c_void_p]),
            "ql_host_v2_encode_setpoint": (ct.c_size_t, [ct.POINTER(ct.c_int16), ct.c_uint8, _U8P]),
            "ql_host_crc16": (ct.c_uint16, [ct.c_char_p, ct.c_size_t]),
            "ql_host_chaskey": (None, [ct.c_char_p, ct.c_int, ct.c_char_p, ct.c_size_t, _U8P]),
            "ql_host_siphash24": (ct.c_uint64, [ct.c_char_p, ct.c_char_p, ct.c_size_t]),
            "ql_host_auth_build_frame": (
                ct.c_size_t,
                [ct.c_char_p, ct.c_uint8, ct.c_uint8, ct.c_char_p, ct.c_uint8, ct.c_uint32, _U8P],
            ),
            "ql_host_v2_set_auth": (None, [ct.c_void_p, ct.c_void_p, ct.c_char_p, ct.c_uint32]),
            "ql_host_auth_highest": (ct.c_uint32, [ct.c_void_p]),
            "ql_host_fw_set_auth": (None, [ct.c_void_p, ct.c_char_p, ct.c_uint32]),
            "ql_host_fw_auth_from_record": (ct.c_int, [ct.c_void_p, ct.c_char_p]),
            "ql_host_fw_auth_highest": (ct.c_uint32, [ct.c_void_p]),
            "ql_host_ctrl_init": (None, [ct.c_void_p, ct.POINTER(Params)]),
            "ql_host_ctrl_update": (
                None,
                [ct.c_void_p, _FP, _FP, _FP, ct.c_float, ct.c_float, _FP],
            ),
            "ql_host_ctrl_state": (None, [ct.c_void_p, _FP, _FP, _FP, ct.POINTER(ct.c_int)]),
            "ql_host_ctrl_set_integrators": (None, [ct.c_void_p, _FP]),
            "ql_host_fw_init": (
                None,
                [
                    ct.c_void_p,
                    ct.POINTER(Params),
                    ct.c_int,
                    ct.c_uint32,
                    ct.c_float,
                    ct.c_float,
                    ct.c_uint32,
                    ct.c_float,
                ],
            ),
            "ql_host_fw_set_reset_cause": (None, [ct.c_void_p, ct.c_int]),
            "ql_host_fw_receive": (
                ct.c_size_t,
                [ct.c_void_p, ct.c_uint32, ct.c_char_p, ct.c_size_t, _U8P, ct.c_size_t],
            ),
            "ql_host_fw_outgoing": (ct.c_size_t, [ct.c_void_p, ct.c_uint32, _U8P]),
            "ql_host_fw_step": (None, [ct.c_void_p, ct.c_uint32, _FP, ct.c_int, _FP]),
            "ql_host_fw_status": (None, [ct.c_void_p, ct.c_uint32, ct.POINTER(Status)]),
            "ql_host_fw_counters": (None, [ct.c_void_p, ct.POINTER(Counters)]),
            "ql_host_fw_heartbeats": (ct.c_uint32, [ct.c_void_p]),
            "ql_host_fw_calibration": (None, [ct.c_void_p, _FP, _FP, ct.POINTER(ct.c_uint32)]),
            "ql_host_ap_setpoint": (None, [ct.c_void_p, ct.c_uint32, _FP, ct.c_int]),
            "ql_host_ap_command": (None, [ct.c_void_p, ct.c_uint32, ct.c_int, _U8P]),
            "ql_host_est_init": (None, [ct.c_void_p, ct.c_float, ct.c_float]),
            "ql_host_est_update": (None, [ct.c_void_p, ct.POINTER(ct.c_int16), ct.c_float, _FP]),
            "ql_host_est_set_integrate_yaw": (None, [ct.c_void_p, ct.c_int]),
            "ql_host_est_set_flight": (None, [ct.c_void_p, ct.c_int, _FP]),
        }
        for name, (res, args) in sig.items():
            fn = getattr(lib, name)
            fn.restype = res
            fn.argtypes = args
        self.msg_words = lib.ql_host_msg_words()
        if lib.ql_host_max_rotors() != MAX_ROTORS:
            raise RuntimeError("qlcore.MAX_ROTORS does not match the library's QL_MAX_ROTORS")
        checks = {4: Params, 5: Status, 6: Counters}
        for k, cls in checks.items():
            if lib.ql_host_sizeof(k) != ct.sizeof(cls):
                raise RuntimeError(
                    f"{cls.__name__} layout differs from the C struct; update qlcore/structs.py"
                )

    def alloc(self, what: int) -> ct.Array[ct.c_char]:
        return ct.create_string_buffer(self.lib.ql_host_sizeof(what))


_CORE: Core | None = None


def core() -> Core:
    """The process-wide loaded library (built on first use)."""
    global _CORE
    if _CORE is None:
        _CORE = Core()
    return _CORE


def f32(values: Sequence[float]) -> ct.Array[ct.c_float]:
    return (ct.c_float * len(values))(*values)
