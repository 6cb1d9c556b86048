"""ctypes mirrors of the core's C structs (layouts checked against the library at load time).

- `Counters`: the decoders' counters (core/wire.h QlCounters), ``to_py`` -> ParserCounters.
- `Params`: core/params.h QlParams, ``from_py`` converts a twin AutopilotParams to float32.
- `Status`: core/autopilot.h QlStatus, the status snapshot (mode, failsafe, attitude, pulses, ...).
"""

from __future__ import annotations

import ctypes as ct

from groundstation.protocol.counters import ParserCounters

MAX_ROTORS = 4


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
            "auth_missing",
            "auth_bad",
            "auth_stale",
        )
    ]

    def to_py(self) -> ParserCounters:
        return ParserCounters(**{f[0]: int(getattr(self, f[0])) for f in self._fields_})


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
