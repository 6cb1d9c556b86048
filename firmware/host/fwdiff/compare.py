"""Comparisons of the C core with the Python reference; each raises `MismatchError` saying
where and how they differ.

- `compare_parsers`: one `Stream` through both decoders, chunk by chunk (decoded messages,
  counters, pending byte counts).
- `_compare_state` / `_compare_outgoing`: one lockstep tick of the firmware (status, pulses,
  attitude, rates, integrators; telemetry and heartbeats), within the tolerances below.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fwdiff.scenario import Report
from fwdiff.streams import Stream

PULSE_TOL_US = 2e-2  # after thousands of float32 steps; within a step the controller is ~5e-4
ANGLE_TOL_RAD = 1e-4
RATE_TOL = 1e-5
INTEGRATOR_TOL_US = 1e-2


class MismatchError(AssertionError):
    """The C core and the Python reference disagree; the message says where and how."""


def _counters(c: object) -> tuple[int, ...]:
    return dataclasses.astuple(c)  # type: ignore[call-overload]


def compare_parsers(py: object, cc: object, stream: Stream, c_stream: Stream | None = None) -> int:
    """Feed ``stream`` to the Python decoder ``py`` and ``c_stream`` (default: the same) to the
    C decoder ``cc``; raise MismatchError at the first difference. Returns the messages compared."""
    cs = stream if c_stream is None else c_stream
    n = 0
    for i, (a, b) in enumerate(zip(stream.chunks, cs.chunks, strict=True)):
        got_py = list(py.feed(a))  # type: ignore[attr-defined]
        got_c = list(cc.feed(b))  # type: ignore[attr-defined]
        if stream.idle[i]:
            got_py += list(py.flush())  # type: ignore[attr-defined]
        if cs.idle[i]:
            got_c += list(cc.flush())  # type: ignore[attr-defined]
        n += len(got_py)
        cp, ccn = _counters(py.counters), _counters(cc.counters)  # type: ignore[attr-defined]
        pp, pc = py.pending, cc.pending  # type: ignore[attr-defined]
        if got_py != got_c or cp != ccn or pp != pc:
            raise MismatchError(
                f"chunk {i} ({a.hex()}):\n  python: {got_py} pending {pp} {py.counters}\n"  # type: ignore[attr-defined]
                f"  C:      {got_c} pending {pc} {cc.counters}"  # type: ignore[attr-defined]
            )
    return n


def _wrap_diff(a: float, b: float) -> float:
    d = (a - b + np.pi) % (2 * np.pi) - np.pi
    return abs(float(d))


def _compare_state(
    k: int, t: int, py_ap: object, cc: object, p_py: tuple, p_c: tuple, rep: Report
) -> None:
    s = py_ap.status(t / 1e6)  # type: ignore[attr-defined]
    c = cc.status(t)  # type: ignore[attr-defined]
    where = f"tick {k} t={t} µs"
    disc_py = (s.mode.value, s.failsafe_stage.value, s.led_on, s.armed, s.setpoints_accepted,
               s.setpoints_rejected, s.unknown_messages, s.loop_count, s.last_seq)  # fmt: skip
    modes = {"calibrating": 0, "disarmed": 1, "armed": 2}
    stages = {"none": 0, "level_descend": 1, "motors_off": 2}
    disc_c = (
        next(k for k, v in modes.items() if v == c.mode),
        next(k for k, v in stages.items() if v == c.failsafe),
        c.led_on, c.armed, c.setpoints_accepted, c.setpoints_rejected, c.unknown_messages,
        c.loop_count, c.last_seq if c.has_seq else None,
    )  # fmt: skip
    if disc_py != disc_c:
        raise MismatchError(f"{where}: state {disc_py} vs {disc_c}")
    if s.last_seq_t is not None and round(s.last_seq_t * 1e6) != c.last_seq_t_us:
        raise MismatchError(f"{where}: last setpoint time {s.last_seq_t} vs {c.last_seq_t_us} µs")
    if (
        abs(s.calibration_remaining_s - c.calibration_remaining_s)
        > 2e-6 + 2e-7 * s.calibration_remaining_s
    ):
        raise MismatchError(
            f"{where}: calibration left {s.calibration_remaining_s} vs {c.calibration_remaining_s}"
        )
    dp = max(abs(a - b) for a, b in zip(p_py, p_c, strict=True))
    da = max(_wrap_diff(a, b) for a, b in zip(s.attitude, c.attitude, strict=True))
    dr = max(abs(a - b) for a, b in zip(s.rates, c.rates, strict=True))
    di = max(abs(a - b) for a, b in zip(s.integrators_us, c.integrators_us, strict=True))
    rep.max_pulse_diff_us = max(rep.max_pulse_diff_us, dp)
    rep.max_angle_diff_rad = max(rep.max_angle_diff_rad, da)
    if dp > PULSE_TOL_US or da > ANGLE_TOL_RAD or dr > RATE_TOL or di > INTEGRATOR_TOL_US:
        raise MismatchError(
            f"{where} ({s.mode.name}, {s.failsafe_stage.name}): pulses {p_py} vs {p_c}; attitude "
            f"{s.attitude} vs {tuple(c.attitude)}; rates {s.rates} vs {tuple(c.rates)}; "
            f"integrators {s.integrators_us} vs {tuple(c.integrators_us)}"
        )


def _compare_outgoing(k: int, t: int, m_py: list, m_c: list, rep: Report) -> None:
    from groundstation.protocol.messages import Heartbeat, Telemetry

    where = f"tick {k} t={t} µs"
    if [type(m) for m in m_py] != [type(m) for m in m_c]:
        raise MismatchError(f"{where}: outgoing {m_py} vs {m_c}")
    for a, b in zip(m_py, m_c, strict=True):
        if isinstance(a, Heartbeat):
            rep.heartbeats += 1
            if a != b:
                raise MismatchError(f"{where}: heartbeat {a} vs {b}")
            continue
        assert isinstance(a, Telemetry) and isinstance(b, Telemetry)
        rep.telemetry += 1
        exact = ("t", "mode", "led_on", "armed", "failsafe", "frames_good", "frames_bad",
                 "bytes_skipped", "last_seq", "last_seq_t", "seq", "reset_cause")  # fmt: skip
        for f in exact:
            if getattr(a, f) != getattr(b, f):
                raise MismatchError(
                    f"{where}: telemetry {f} {getattr(a, f)} vs {getattr(b, f)}\n{a}\n{b}"
                )
        one = np.radians(0.01) + 1e-9  # one count of 0.01°
        ok = (
            abs(a.calibration_remaining_s - b.calibration_remaining_s) <= 0.01 + 1e-9
            and all(_wrap_diff(x, y) <= one for x, y in zip(a.attitude, b.attitude, strict=True))
            and all(
                abs(x - y) <= np.radians(0.1) + 1e-9 for x, y in zip(a.rates, b.rates, strict=True)
            )
            and all(abs(x - y) <= 0.1 + 1e-9 for x, y in zip(a.pulses_us, b.pulses_us, strict=True))
            and abs(a.loop_rate_hz - b.loop_rate_hz) <= 0.1 + 1e-9
        )
        if not ok:
            raise MismatchError(f"{where}: telemetry values beyond one count\n{a}\n{b}")
