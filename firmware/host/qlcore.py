"""ctypes binding of the firmware core built as a host shared library (``make -C firmware host``).

Used by tests/test_firmware_*.py to drive the C core side by side with firmware_emu's twin.
`build()` runs the Makefile under a file lock (pytest-xdist workers may race) and returns the
library path; the wrappers below mirror the twin's Python objects closely enough that a test
can feed both the same inputs:

- `V2Decoder` / `V1Decoder`: ``feed(bytes) -> list[Message]``, ``flush()``, ``counters``
  (a groundstation ParserCounters), ``pending``; messages are rebuilt with the protocol
  package's own scaling from the integers the C decoder produced.
- `Controller`: the AttitudeController's ``update`` / ``reset`` / ``integrators_us``.
- `Firmware`: the board comms (``receive``, ``outgoing``, ``step``, ``status``) on a uint32
  microsecond clock.
"""

from __future__ import annotations

import ctypes as ct
import fcntl
import os
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from groundstation.protocol import v2
from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.messages import (
    ACK_REASON_TEXT,
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Heartbeat,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.scaling import angle_from_counts

FIRMWARE = Path(__file__).resolve().parent.parent
LIB = FIRMWARE / "build" / "host" / "libquadlink_core.so"

_FP = ct.POINTER(ct.c_float)
_U8P = ct.POINTER(ct.c_uint8)
_I32P = ct.POINTER(ct.c_int32)


def make(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    """``make -C firmware ARGS`` under a file lock: pytest-xdist workers share the build tree."""
    lock = FIRMWARE / "build" / ".make.lock"
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        r = subprocess.run(
            ["make", "-C", str(FIRMWARE), f"-j{os.cpu_count() or 2}", *args],
            capture_output=True,
            text=True,
            env={**os.environ, "MAKEFLAGS": ""},
            timeout=600,
        )
    if check and r.returncode != 0:
        raise RuntimeError(f"make {' '.join(args)} failed:\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
    return r


def build() -> Path:
    """Build (or bring up to date) the host library; returns its path."""
    make("host")
    return LIB


class Counters(ct.Structure):
    _fields_ = [
        (n, ct.c_uint32)
        for n in (
            "bytes_in",
            "frames_ok",
            "bytes_skipped",
            "bad_crc",
            "bad_length",
            "oversize",
            "unknown_id",
            "unexpected_id",
            "implausible",
            "truncated",
        )
    ]

    def to_py(self) -> ParserCounters:
        return ParserCounters(**{f[0]: int(getattr(self, f[0])) for f in self._fields_})


MAX_ROTORS = 4


class Params(ct.Structure):
    """core/params.h QlParams; `from_py` converts a twin AutopilotParams (to float32)."""

    _fields_ = [
        ("mixer", (ct.c_float * 3) * MAX_ROTORS),
        ("n_rotors", ct.c_uint8),
        ("rate_hz", ct.c_float),
        ("angle_p", ct.c_float * 3),
        ("rate_limit_rad_s", ct.c_float * 3),
        ("rate_p_us", ct.c_float * 3),
        ("rate_i_us", ct.c_float * 3),
        ("integrator_limit_us", ct.c_float * 3),
        ("output_limit_us", ct.c_float * 3),
        ("tilt_limit_rad", ct.c_float),
        ("gyro_range_rad_s", ct.c_float),
        ("pulse_min_us", ct.c_float),
        ("pulse_max_us", ct.c_float),
        ("pulse_off_us", ct.c_float),
        ("arm_thrust_max_us", ct.c_float),
        ("setpoint_thrust_min_us", ct.c_float),
        ("setpoint_thrust_max_us", ct.c_float),
        ("calibration_delay_s", ct.c_float),
        ("calibration_window_s", ct.c_float),
        ("failsafe_descend_after_s", ct.c_float),
        ("failsafe_off_after_s", ct.c_float),
        ("descent_pulse_us", ct.c_float),
    ]

    @classmethod
    def from_py(cls, p: object) -> Params:
        out = cls()
        mixer = p.mixer  # type: ignore[attr-defined]
        if len(mixer) > MAX_ROTORS:
            raise ValueError(f"the core is built for at most {MAX_ROTORS} rotors")
        for i, row in enumerate(mixer):
            for j in range(3):
                out.mixer[i][j] = row[j]
        out.n_rotors = len(mixer)
        for field in cls._fields_[2:]:
            name = field[0]
            val = getattr(p, name)
            if isinstance(val, tuple):
                arr = getattr(out, name)
                for i, x in enumerate(val):
                    arr[i] = x
            else:
                setattr(out, name, val)
        return out


class Status(ct.Structure):
    _fields_ = [
        ("mode", ct.c_uint8),
        ("failsafe", ct.c_uint8),
        ("led_on", ct.c_bool),
        ("armed", ct.c_bool),
        ("calibration_remaining_s", ct.c_float),
        ("attitude", ct.c_float * 3),
        ("rates", ct.c_float * 3),
        ("pulses_us", ct.c_float * MAX_ROTORS),
        ("integrators_us", ct.c_float * 3),
        ("has_seq", ct.c_bool),
        ("last_seq", ct.c_uint8),
        ("last_seq_t_us", ct.c_uint32),
        ("setpoints_accepted", ct.c_uint32),
        ("setpoints_rejected", ct.c_uint32),
        ("unknown_messages", ct.c_uint32),
        ("loop_count", ct.c_uint32),
    ]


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
            "ql_host_est_init": (None, [ct.c_void_p, ct.c_float]),
            "ql_host_est_update": (None, [ct.c_void_p, ct.POINTER(ct.c_int16), ct.c_float, _FP]),
            "ql_host_est_set_integrate_yaw": (None, [ct.c_void_p, ct.c_int]),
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
                    f"{cls.__name__} layout differs from the C struct; update qlcore.py"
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


# ----------------------------------------------------------------------------- messages
def message_from_words(w: Sequence[int], v1_units: bool = False) -> object:
    """The protocol package's Message for one decoded C message (its integer fields)."""
    mid, seq, f = w[0], w[1], w[2:]
    a = angle_from_counts
    if mid == v2.MsgId.SETPOINT:
        if v1_units:  # v1: whole degrees and µs, seq 0 (the C side scaled them by 100 and 10)
            import math

            r = math.radians
            return Setpoint(
                r(f[0] // 100), r(f[1] // 100), r(f[2] // 100), float(f[3] // 10), r(f[4] // 100), 0
            )
        return Setpoint(
            a(f[0], v2.CDEG),
            a(f[1], v2.CDEG),
            a(f[2], v2.CDEG),
            f[3] / v2.DUS,
            a(f[4], v2.CDEG),
            seq,
        )
    if mid == v2.MsgId.COMMAND:
        return Command(CommandKind(f[0]), seq)
    if mid == v2.MsgId.ACK:
        code = AckReason(f[2])
        return CommandAck(CommandKind(f[0]), seq, bool(f[1]), ACK_REASON_TEXT[code], code)
    if mid == v2.MsgId.HEARTBEAT:
        return Heartbeat((f[0] & 0xFFFFFFFF) / 1000.0, f[1], seq)
    if mid == v2.MsgId.TELEMETRY:
        t_ms = f[0] & 0xFFFFFFFF
        flags = f[2]
        has = bool(flags & v2.FLAG_HAS_SEQ)
        return Telemetry(
            t=t_ms / 1000.0,
            mode=VehicleMode(f[1]),
            led_on=bool(flags & v2.FLAG_LED),
            calibration_remaining_s=f[4] / v2.CAL_REMAINING_PER_S,
            armed=bool(flags & v2.FLAG_ARMED),
            failsafe=Failsafe(f[3]),
            attitude=(a(f[5], v2.CDEG), a(f[6], v2.CDEG), a(f[7], v2.CDEG)),
            rates=(a(f[8], v2.DDEG_S), a(f[9], v2.DDEG_S), a(f[10], v2.DDEG_S)),
            pulses_us=(f[11] / v2.DUS, f[12] / v2.DUS, f[13] / v2.DUS, f[14] / v2.DUS),
            loop_rate_hz=f[15] / v2.LOOP_RATE_PER_HZ,
            frames_good=f[16],
            frames_bad=f[17],
            bytes_skipped=f[18],
            last_seq=f[19] if has else None,
            last_seq_t=(t_ms - f[20]) / 1000.0 if has else None,
            seq=seq,
        )
    raise ValueError(f"C decoder returned unknown id {mid}")


class _Decoder:
    _prefix = ""
    _kind = 0
    _v1 = False

    def __init__(self, cap: int = 256) -> None:
        self.c = core()
        self.buf = self.c.alloc(self._kind)
        self._cap = cap
        self._out = (ct.c_int32 * (cap * self.c.msg_words))()
        self._feed = getattr(self.c.lib, f"ql_host_{self._prefix}_feed")
        self._flush = getattr(self.c.lib, f"ql_host_{self._prefix}_flush")
        self._counters = getattr(self.c.lib, f"ql_host_{self._prefix}_counters")
        self._pending = getattr(self.c.lib, f"ql_host_{self._prefix}_pending")

    def _collect(self, n: int) -> list[object]:
        if n > self._cap:
            raise RuntimeError(f"{n} messages in one call; raise cap (is {self._cap})")
        w = self.c.msg_words
        raw = self._out[: n * w]
        return [message_from_words(raw[i * w : (i + 1) * w], self._v1) for i in range(n)]

    def feed(self, data: bytes) -> list[object]:
        data = bytes(data)
        return self._collect(self._feed(self.buf, data, len(data), self._out, self._cap))

    def flush(self) -> list[object]:
        return self._collect(self._flush(self.buf, self._out, self._cap))

    @property
    def counters(self) -> ParserCounters:
        c = Counters()
        self._counters(self.buf, ct.byref(c))
        return c.to_py()

    @property
    def pending(self) -> int:
        return int(self._pending(self.buf))


class V2Decoder(_Decoder):
    """The C v2 decoder; ``accept``: message ids taken (default: all known)."""

    _prefix = "v2"
    _kind = 0

    def __init__(
        self, accept: Sequence[int] | frozenset[int] | None = None, cap: int = 256
    ) -> None:
        super().__init__(cap)
        ids = list(v2.MsgId) if accept is None else list(accept)
        mask = 0
        for i in ids:
            if int(i) < 32:
                mask |= 1 << int(i)
        self.c.lib.ql_host_v2_init(self.buf, mask)


class V1Decoder(_Decoder):
    _prefix = "v1"
    _kind = 1
    _v1 = True

    def __init__(self, cap: int = 256) -> None:
        super().__init__(cap)
        self.c.lib.ql_host_v1_init(self.buf)


# ----------------------------------------------------------------------------- controller
class Controller:
    """The C AttitudeController (float32 throughout)."""

    def __init__(self, params: object) -> None:
        self.c = core()
        self.params = Params.from_py(params)  # kept alive: the C side holds a pointer
        self.buf = self.c.alloc(2)
        self.n = self.params.n_rotors
        self.c.lib.ql_host_ctrl_init(self.buf, ct.byref(self.params))
        self._pulses = (ct.c_float * MAX_ROTORS)()

    def update(
        self,
        sp: Sequence[float],
        att: Sequence[float],
        rates: Sequence[float],
        thrust_us: float,
        dt: float,
    ) -> tuple[float, ...]:
        self.c.lib.ql_host_ctrl_update(
            self.buf, f32(sp), f32(att), f32(rates), thrust_us, dt, self._pulses
        )
        return tuple(self._pulses[: self.n])

    def state(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], bool]:
        i, r, u = (ct.c_float * 3)(), (ct.c_float * 3)(), (ct.c_float * 3)()
        sat = ct.c_int()
        self.c.lib.ql_host_ctrl_state(self.buf, i, r, u, ct.byref(sat))
        return tuple(i), tuple(r), tuple(u), bool(sat.value)

    @property
    def integrators_us(self) -> tuple[float, ...]:
        return self.state()[0]

    @integrators_us.setter
    def integrators_us(self, v: Sequence[float]) -> None:
        self.c.lib.ql_host_ctrl_set_integrators(self.buf, f32(v))


# ----------------------------------------------------------------------------- firmware
@dataclass
class CalibrationState:
    angle_offsets: tuple[float, float]
    gyro_biases: tuple[float, float, float]
    samples: int


class Firmware:
    """The C board comms + autopilot on a uint32 microsecond clock."""

    def __init__(
        self,
        params: object,
        protocol: str = "v2",
        t_boot_us: int = 0,
        telemetry_rate_hz: float = 10.0,
        heartbeat_rate_hz: float = 1.0,
        baud: int = 19200,
        idle_chars: float = 3.0,
    ) -> None:
        self.c = core()
        self.params = Params.from_py(params)
        self.buf = self.c.alloc(3)
        proto = {"v1": 1, "v2": 2}[protocol]
        self.c.lib.ql_host_fw_init(
            self.buf,
            ct.byref(self.params),
            proto,
            t_boot_us,
            telemetry_rate_hz,
            heartbeat_rate_hz,
            baud,
            idle_chars,
        )
        self._reply = (ct.c_uint8 * 4096)()
        self._pulses = (ct.c_float * MAX_ROTORS)()

    def receive(self, t_us: int, data: bytes) -> bytes:
        data = bytes(data)
        n = self.c.lib.ql_host_fw_receive(self.buf, t_us, data, len(data), self._reply, 4096)
        return bytes(self._reply[:n])

    def outgoing(self, t_us: int) -> bytes:
        n = self.c.lib.ql_host_fw_outgoing(self.buf, t_us, self._reply)
        return bytes(self._reply[:n])

    def step(
        self, t_us: int, imu6: Sequence[float], trig: Sequence[float] | None = None
    ) -> tuple[float, ...]:
        """One loop iteration; ``imu6``: roll, pitch, yaw, p, q, r; ``trig``: optionally
        sin/cos of roll and pitch as an estimator passes them (sin r, cos r, sin p, cos p)."""
        vals = list(imu6) + (list(trig) if trig is not None else [0.0, 1.0, 0.0, 1.0])
        self.c.lib.ql_host_fw_step(self.buf, t_us, f32(vals), int(trig is not None), self._pulses)
        return tuple(self._pulses[: self.params.n_rotors])

    def status(self, t_us: int) -> Status:
        s = Status()
        self.c.lib.ql_host_fw_status(self.buf, t_us, ct.byref(s))
        return s

    @property
    def counters(self) -> ParserCounters:
        c = Counters()
        self.c.lib.ql_host_fw_counters(self.buf, ct.byref(c))
        return c.to_py()

    @property
    def heartbeats(self) -> int:
        return int(self.c.lib.ql_host_fw_heartbeats(self.buf))

    def calibration(self) -> CalibrationState:
        o, b, n = (ct.c_float * 2)(), (ct.c_float * 3)(), ct.c_uint32()
        self.c.lib.ql_host_fw_calibration(self.buf, o, b, ct.byref(n))
        return CalibrationState((o[0], o[1]), (b[0], b[1], b[2]), int(n.value))

    def handle_setpoint(self, t_us: int, sp: Setpoint) -> None:
        v = f32([sp.roll, sp.pitch, sp.yaw, sp.thrust_us, sp.yaw_mocap])
        self.c.lib.ql_host_ap_setpoint(self.buf, t_us, v, sp.seq & 0xFF)

    def handle_command(self, t_us: int, kind: int) -> tuple[int, bool, int]:
        a = (ct.c_uint8 * 3)()
        self.c.lib.ql_host_ap_command(self.buf, t_us, int(kind), a)
        return a[0], bool(a[1]), a[2]


class Estimator:
    """The C attitude estimator fed with raw MPU-6000 words (sensor frame)."""

    def __init__(self, tau_s: float = 1.0) -> None:
        self.c = core()
        self.buf = self.c.alloc(7)
        self.c.lib.ql_host_est_init(self.buf, tau_s)
        self._out = (ct.c_float * 10)()

    def update(self, raw7: Sequence[int], dt: float) -> tuple[float, ...]:
        """Returns roll, pitch, yaw, p, q, r, sin roll, cos roll, sin pitch, cos pitch."""
        r = (ct.c_int16 * 7)(*(int(x) for x in raw7))
        self.c.lib.ql_host_est_update(self.buf, r, dt, self._out)
        return tuple(self._out)

    def integrate_yaw(self, on: bool) -> None:
        self.c.lib.ql_host_est_set_integrate_yaw(self.buf, int(on))
