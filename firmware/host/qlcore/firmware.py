"""The C board comms + autopilot (modes, arming, two-stage failsafe, calibration):
`CoreFirmware` with ``receive``, ``outgoing``, ``step``, ``status`` on a uint32 microsecond clock.
"""

from __future__ import annotations

import ctypes as ct
from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.protocol.counters import ParserCounters
from groundstation.protocol.messages import Setpoint
from qlcore.lib import core, f32
from qlcore.structs import MAX_ROTORS, Counters, Params, Status


@dataclass
class CalibrationState:
    angle_offsets: tuple[float, float]
    gyro_biases: tuple[float, float, float]
    samples: int


class CoreFirmware:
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
        reset_cause: int = 0,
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
        if reset_cause:  # ql_fw_init sets power-on (0), like the twin's FirmwareConfig
            self.c.lib.ql_host_fw_set_reset_cause(self.buf, int(reset_cause))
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

    def set_auth(self, key: bytes, floor: int = 0) -> None:
        """Take authenticated frames only (core/comms.h ql_fw_set_auth)."""
        self.c.lib.ql_host_fw_set_auth(self.buf, bytes(key), floor)

    def auth_from_record(self, record: bytes) -> bool:
        """Authentication from an EEPROM key record (core/auth.h); False if it is not one."""
        return bool(self.c.lib.ql_host_fw_auth_from_record(self.buf, bytes(record)))

    @property
    def auth_highest(self) -> int:
        return int(self.c.lib.ql_host_fw_auth_highest(self.buf))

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
