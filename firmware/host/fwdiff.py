"""Differential harness: the C core (via qlcore) against the Python reference, same inputs.

Parser streams are built with the protocol fuzzers' own generators and corruptions
(tests/test_protocol_corruption.py: message makers, `corrupt`, the event layout of its `run`),
then cut into random chunks with idle gaps; `compare_parsers` feeds one stream to both
decoders and raises `MismatchError` at the first chunk where the decoded messages, the counters or
the pending byte counts differ.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np


class MismatchError(AssertionError):
    """The C core and the Python reference disagree; the message says where and how."""


@dataclass
class Stream:
    """Bytes in chunks; ``idle[i]``: the link goes idle (flush) after chunk i."""

    chunks: list[bytes]
    idle: list[bool]

    def with_flipped_byte(self, chunk: int, index: int, mask: int = 0x01) -> Stream:
        c = bytearray(self.chunks[chunk])
        c[index] ^= mask
        chunks = list(self.chunks)
        chunks[chunk] = bytes(c)
        return Stream(chunks, list(self.idle))


def _chunked(data: bytes, rng: np.random.Generator, max_chunks: int = 4) -> list[bytes]:
    k = int(rng.integers(1, max_chunks + 1))
    if k == 1 or len(data) < 2:
        return [data]
    cuts = sorted(int(c) for c in rng.integers(0, len(data) + 1, k - 1))
    edges = [0, *cuts, len(data)]
    return [data[a:b] for a, b in itertools.pairwise(edges)]


def fuzz_streams(
    frames: Sequence[bytes],
    corrupt: Callable[[int, bytes, bytes, np.random.Generator], bytes],
    n_classes: int,
    seed: int,
) -> Iterator[Stream]:
    """One stream per event of the protocol fuzzer: a corrupted frame, sometimes garbage, then
    the intact frame (sometimes twice, sometimes held back and sent after the next event's);
    randomly chunked; the link goes idle after the event half of the time."""
    rng = np.random.default_rng(seed)
    n = len(frames) // 2
    classes = rng.integers(0, n_classes, n)
    garbage_len = np.where(rng.random(n) < 0.2, rng.integers(1, 24, n), 0)
    dup = rng.random(n) < 0.05
    swap = rng.random(n) < 0.05
    idle = rng.random(n) < 0.5
    held: bytes | None = None
    for i in range(n):
        bad = corrupt(int(classes[i]), frames[2 * i], frames[2 * i + 1], rng)
        good = frames[2 * i + 1]
        data = bad + rng.integers(0, 256, int(garbage_len[i]), dtype=np.uint8).tobytes()
        if swap[i] and held is None:
            held = good
        else:
            data += good + (good if dup[i] else b"")
            if held is not None:
                data += held
                held = None
        chunks = _chunked(data, rng)
        flags = [False] * len(chunks)
        flags[-1] = bool(idle[i])
        yield Stream(chunks, flags)


def noise_streams(frames: Sequence[bytes], n: int, seed: int) -> Iterator[Stream]:
    """Byte soup rich in sync bytes and plausible lengths/ids, with intact frames mixed in:
    exercises the HUNT/LEN/ID paths and the replay of nested candidates."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        parts = []
        for _ in range(int(rng.integers(1, 5))):
            r = rng.random()
            if r < 0.4:
                parts.append(frames[int(rng.integers(0, len(frames)))])
            elif r < 0.7:
                f = frames[int(rng.integers(0, len(frames)))]
                parts.append(f[: int(rng.integers(1, len(f)))])  # truncated
            else:
                b = rng.integers(0, 256, int(rng.integers(1, 30)), dtype=np.uint8)
                b[rng.random(b.size) < 0.3] = 0xA5
                parts.append(b.tobytes())
        data = b"".join(parts)
        chunks = _chunked(data, rng, 6)
        flags = [bool(rng.random() < 0.3) for _ in chunks]
        yield Stream(chunks, flags)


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


# ============================================================================= firmware lockstep
# Times: the C side runs on integer microseconds, the twin on float seconds (t_us / 1e6). The
# scenario keeps the two clocks' events apart so that no comparison is an exact tie (which
# float seconds could resolve either way): boot ≡ 3, loop ticks ≡ 0 and receive times ≡ 1
# (mod 10 µs), and ticks avoid ≡ 500 (mod 1000 µs) (millisecond rounding of telemetry time).

STEP_US = 5000
PULSE_TOL_US = 2e-2  # after thousands of float32 steps; within a step the controller is ~5e-4
ANGLE_TOL_RAD = 1e-4
RATE_TOL = 1e-5
INTEGRATOR_TOL_US = 1e-2


@dataclass
class Scenario:
    seed: int
    protocol: str = "v2"
    seconds: float = 8.0
    calibration_delay_s: float = 0.6
    calibration_window_s: float = 0.3
    trig: bool = False  # pass estimator-style sin/cos with the IMU samples
    direct_commands: bool = False  # v1: commands go straight to the autopilots
    corruption: float = 2e-3  # per-byte bit-flip probability on the uplink


@dataclass
class Report:
    ticks: int = 0
    transitions: list[tuple[int, str, str]] = dataclasses.field(default_factory=list)
    acks: int = 0
    telemetry: int = 0
    heartbeats: int = 0
    setpoints_accepted: int = 0
    setpoints_rejected: int = 0
    max_pulse_diff_us: float = 0.0
    max_angle_diff_rad: float = 0.0
    armed_ticks: int = 0
    levels: set[str] = dataclasses.field(default_factory=set)


def _wrap_diff(a: float, b: float) -> float:
    d = (a - b + np.pi) % (2 * np.pi) - np.pi
    return abs(float(d))


def _ground_script(sc: Scenario, rng: np.random.Generator, boot_us: int, end_us: int) -> list:
    """(t_us, message) pairs the ground station sends, in flight-like phases: idle set points
    (sometimes an early ARM, refused while calibrating, or with too much thrust), ARM, flight
    set points at 10-20 Hz with link losses of 0.2-3 s (both failsafe stages), CALIBRATE while
    armed (refused), DISARM or KILL, CALIBRATE while disarmed; heartbeats about once a second."""
    from groundstation.protocol.messages import Command, CommandKind, Heartbeat, Setpoint

    out: list[tuple[int, object]] = []
    seq = 0
    t = boot_us + int(rng.integers(0, 100_000))
    cal_end = boot_us + int((sc.calibration_delay_s + sc.calibration_window_s) * 1e6)

    def sp(t: int, thrust: float, tilt_deg: float = 35.0) -> None:
        nonlocal seq
        ang = rng.uniform(-1, 1, 4) * np.radians([tilt_deg, tilt_deg, 180, 180])
        if rng.random() < 0.02:
            thrust = float(rng.choice([800.0, 2300.0]))  # valid on the wire, not for the autopilot
        out.append(
            (t, Setpoint(float(ang[0]), float(ang[1]), float(ang[2]), thrust, float(ang[3]), seq))
        )
        seq = (seq + 1) & 0xFF

    def cmd(t: int, kind: int) -> None:
        out.append((t, Command(CommandKind(kind), int(rng.integers(0, 256)))))

    def period() -> int:
        return int(rng.integers(50_000, 100_000))

    next_hb = t
    while t < end_us:
        # idle phase: low thrust, maybe a premature or refused ARM
        t_idle_end = max(
            t + int(rng.integers(150_000, 400_000)), cal_end if rng.random() < 0.8 else t
        )
        while t < t_idle_end:
            sp(t, float(rng.uniform(1000, 1140)) if rng.random() < 0.9 else 1300.0, 5.0)
            if rng.random() < 0.05:
                cmd(t + 1000, 1)  # ARM
            t += period()
        cmd(t, 1)  # ARM
        # flight phase
        t_flight_end = t + int(rng.integers(800_000, 3_000_000))
        while t < t_flight_end:
            r = rng.random()
            if r < 0.04:
                t += int(rng.choice([200_000, 450_000, 700_000, 1_500_000, 2_600_000]))  # link loss
            elif r < 0.06:
                cmd(t, 3)  # CALIBRATE while armed: refused
            elif r < 0.07:
                cmd(t, 1)  # ARM again: already armed
            sp(t, float(rng.uniform(1250, 1850)))
            t += period()
        cmd(t, int(rng.choice([2, 4])))  # DISARM or KILL
        t += period()
        if rng.random() < 0.3:
            cmd(t, 3)  # CALIBRATE while disarmed: restarts the window
            t += period()
        if t >= next_hb:
            out.append((t, Heartbeat(float(t) / 1e6, 2, int(rng.integers(0, 256)))))
            next_hb = t + 1_000_000
    out.sort(key=lambda e: e[0])
    return out


def run_firmware_scenario(sc: Scenario, c_params_overrides: dict | None = None) -> Report:
    """Fly one scenario through the twin (Firmware + Autopilot) and the C core in lockstep;
    raise MismatchError at the first tick where they disagree."""
    import qlcore

    from firmware_emu.autopilot import Autopilot
    from firmware_emu.autopilot_params import autopilot_params_for
    from firmware_emu.firmware import Firmware, FirmwareConfig
    from firmware_emu.imu import ImuSample
    from firmware_emu.vehicles import HORC250
    from groundstation.protocol import v1, v2
    from groundstation.protocol.messages import Command, Setpoint
    from groundstation.protocol.parser import ground_decoder

    rng = np.random.default_rng(sc.seed)
    params = autopilot_params_for(
        HORC250,
        calibration_delay_s=sc.calibration_delay_s,
        calibration_window_s=sc.calibration_window_s,
    )
    c_params = dataclasses.replace(params, **c_params_overrides) if c_params_overrides else params
    boot_us = 10 * int(rng.integers(0, 100_000)) + 3
    py_ap = Autopilot(params, t_boot=boot_us / 1e6)
    py = Firmware(py_ap, FirmwareConfig(protocol=sc.protocol))
    cc = qlcore.Firmware(c_params, sc.protocol, boot_us)
    n_ticks = int(sc.seconds * 1e6 / STEP_US)
    end_us = boot_us + n_ticks * STEP_US
    script = _ground_script(sc, rng, boot_us, end_us)
    # ---- the uplink byte stream: frames queued at their send time, drained like a UART
    pending = bytearray()
    direct: list[tuple[int, object]] = []
    si = 0
    dec_py, dec_c = ground_decoder(), ground_decoder()
    rep = Report()
    truth = np.zeros(6)
    prev = (py_ap.mode.name, py_ap.failsafe.name)
    for k in range(n_ticks):
        t = 10 * ((boot_us + k * STEP_US) // 10) + 10 * int(rng.integers(-40, 41))
        if t % 1000 == 500:
            t += 10
        t_rx = t - 9
        while si < len(script) and script[si][0] <= t_rx:
            msg = script[si][1]
            si += 1
            if sc.protocol == "v2":
                frame = bytearray(v2.encode(msg))
            elif isinstance(msg, Setpoint):
                frame = bytearray(v1.encode_setpoint(msg))
            else:
                if sc.direct_commands and isinstance(msg, Command):
                    direct.append((t_rx, msg))
                continue
            for i in range(len(frame)):
                if rng.random() < sc.corruption:
                    frame[i] ^= 1 << int(rng.integers(0, 8))
            pending += frame
            if rng.random() < 0.01:
                pending += rng.integers(0, 256, int(rng.integers(1, 12)), dtype=np.uint8).tobytes()
        n = min(len(pending), int(rng.poisson(10)))
        data = bytes(pending[:n])
        del pending[:n]
        # ---- receive: bytes -> parser -> autopilot -> acks
        r_py = py.receive(t_rx / 1e6, data)
        r_c = cc.receive(t_rx, data)
        if r_py != r_c:
            raise MismatchError(f"tick {k} t={t_rx} µs: acks {r_py.hex()} vs {r_c.hex()}")
        rep.acks += len(r_py) // (v2.OVERHEAD + v2.PAYLOAD_LEN[v2.MsgId.ACK])
        for t_cmd, cmd in direct:
            a_py = py_ap.handle_command(t_cmd / 1e6, cmd)  # type: ignore[arg-type]
            a_c = cc.handle_command(t_cmd, int(cmd.kind))  # type: ignore[attr-defined]
            code = int(v2.ack_reason_code(a_py))
            if (int(a_py.kind), a_py.accepted, code) != a_c:
                raise MismatchError(f"tick {k}: direct command {cmd}: {a_py} vs {a_c}")
        direct.clear()
        # ---- outgoing: telemetry 10 Hz, heartbeat 1 Hz
        o_py, o_c = py.outgoing(t / 1e6), cc.outgoing(t)
        m_py, m_c = list(dec_py.feed(o_py)), list(dec_c.feed(o_c))
        _compare_outgoing(k, t, m_py, m_c, rep)
        # ---- IMU sample and loop step
        truth[:2] = np.clip(truth[:2] + rng.normal(0, 0.01, 2), -0.5, 0.5)
        truth[2] += rng.normal(0, 0.01)
        truth[3:] = rng.normal(0, 0.6, 3)
        imu = [float(np.float32(x)) for x in truth + rng.normal(0, 0.003, 6)]
        u = rng.random()
        if u < 0.002:
            imu[int(rng.integers(0, 6))] = float(rng.choice([np.nan, np.inf, -np.inf]))
        elif u < 0.004:
            imu[int(rng.integers(3, 6))] = float(np.float32(rng.choice([-60.0, 60.0])))
        elif u < 0.006:
            imu[0] = float(np.float32(imu[0] + rng.choice([-2 * np.pi, 2 * np.pi])))
        trig = None
        if sc.trig:
            pairs = ((0, np.sin), (0, np.cos), (1, np.sin), (1, np.cos))
            with np.errstate(invalid="ignore"):
                trig = [float(np.float32(f(imu[i]))) for i, f in pairs]
        p_py = py_ap.step(t / 1e6, ImuSample(t / 1e6, *imu))
        p_c = cc.step(t, imu, trig)
        _compare_state(k, t, py_ap, cc, p_py, p_c, rep)
        now = (py_ap.mode.name, py_ap.failsafe.name)
        if now != prev:
            rep.transitions.append((k, *now))
            prev = now
        rep.armed_ticks += py_ap.mode.name == "ARMED"
        rep.levels.add(py_ap.failsafe.name)
        rep.ticks += 1
    rep.setpoints_accepted = py_ap.status(0.0).setpoints_accepted
    rep.setpoints_rejected = py_ap.status(0.0).setpoints_rejected
    return rep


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
                 "bytes_skipped", "last_seq", "last_seq_t", "seq")  # fmt: skip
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
