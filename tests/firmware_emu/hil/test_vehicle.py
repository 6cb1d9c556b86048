"""The flight ELF standing in for the firmware twin (firmware_emu/hil/vehicle.py).

First the seam with a stand-in chip (fast): the world's time locked to the chip's cycles, ESC
outputs without pulses read as off, the status from the chip's own telemetry, threads that do
not change the result. Then the real ELF under simavr (slow): the lockstep hover against the
twin's criteria and trajectory, the contract (link-loss failsafe stages, arming refused while
calibrating, kill at once) and one real-time flight of telemetry over a pty.
"""

from __future__ import annotations

import dataclasses
import math
import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from firmware_emu.autopilot.comms import FirmwareConfig
from firmware_emu.autopilot.types import AutopilotMode, FailsafeStage
from firmware_emu.hil.imu import MpuModel
from firmware_emu.hil.vehicle import ChipAutopilot, chip_onboard
from firmware_emu.link.setup import LinkSetup
from firmware_emu.physics.imu import ImuParams
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.sim.link import LockstepLink
from firmware_emu.sim.world import World
from groundstation.protocol import v2
from groundstation.protocol.codecs import codec_for
from groundstation.protocol.messages import (
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from tests.support.hil import difference

TEST_CAL_S = 2.0  # the test ELF's calibration (firmware/Makefile HIL_TEST_CAL_S)


def _off(pulses: tuple[float, ...]) -> bool:
    """ESCs at pulse_off (1000 us), as measured from the pins' edges: the timers count in
    0.5 us steps and the edges land up to ~0.7 us late (measured 1000.25-1000.69 us)."""
    return all(999.5 <= x < 1001.0 for x in pulses)


# -- a stand-in chip: the seam alone ------------------------------------------------------------
class FakeChip:
    cpu_hz = 16_000_000

    def __init__(self) -> None:
        self._cycles = 0
        self.runs: list[int] = []
        self.samples: list[tuple[tuple[float, ...], tuple[float, ...], float]] = []
        self.rx = b""
        self.tx = b""
        self.widths = (math.nan,) * 4
        self.counts = (0, 0, 0, 0)
        self.state = "running"
        self.closed = False

    @property
    def cycles(self) -> int:
        return self._cycles

    def run_until(self, cycle: int) -> None:
        self.runs.append(cycle)
        self._cycles = cycle
        if cycle >= 800_000:  # 50 ms: the ESCs start (pulse widths follow the sample's gyro z)
            self.widths = (1100.0, 1200.0, 1300.0, 1000.0 + 1000.0 * self.samples[-1][1][2])
            self.counts = tuple(c + 2 for c in self.counts)  # type: ignore[assignment]

    def set_mpu_sample_si(self, accel, gyro, temp) -> None:  # type: ignore[no-untyped-def]
        self.samples.append((tuple(accel), tuple(gyro), temp))

    def uart_write(self, data: bytes) -> None:
        self.rx += data

    def uart_read(self) -> bytes:
        out, self.tx = self.tx, b""
        return out

    def pulses_us(self) -> tuple[float, float, float, float]:
        return self.widths

    def pulse_counts(self) -> tuple[int, int, int, int]:
        return self.counts

    def close(self) -> None:
        self.closed = True


def _telemetry(mode: VehicleMode, t: float = 1.0) -> Telemetry:
    return Telemetry(t, mode, mode is VehicleMode.CALIBRATING, 0.0, mode is VehicleMode.ARMED,
                     Failsafe.NONE, (0.01, -0.02, 0.3), (0.0, 0.0, 0.0),
                     (1000.0, 1000.0, 1000.0, 1000.0), 200.0, 7, 1, 0, 5, 0.9)  # fmt: skip


def _fake_world(threaded: bool = False) -> tuple[World, FakeChip, ChipAutopilot]:
    chip = FakeChip()
    made: list[ChipAutopilot] = []

    def make(name, imu, params, t_boot):  # type: ignore[no-untyped-def]
        ob = ChipAutopilot(chip, MpuModel(imu), t_boot, pulse_off_us=params.pulse_off_us,
                           calibration_delay_s=TEST_CAL_S, threaded=threaded)  # fmt: skip
        made.append(ob)
        return ob

    w = World(rng=np.random.default_rng(1))
    w.add_vehicle("quad1", HORC250, onboard=make)
    return w, chip, made[0]


def test_world_time_is_chip_cycles_at_16_mhz() -> None:
    w, chip, _ = _fake_world()
    for _ in range(1000):
        w.step()
    assert chip.runs == [80_000 * (k + 1) for k in range(1000)]  # exact, no float drift
    assert w.t == pytest.approx(5.0)


def test_outputs_without_pulses_read_off_then_the_measured_widths() -> None:
    w, chip, _ = _fake_world()
    w.step()
    assert w.vehicles["quad1"].pulses_us == (1000.0,) * 4  # nan before the first pulse
    for _ in range(10):
        w.step()
    assert w.vehicles["quad1"].pulses_us[:3] == (1100.0, 1200.0, 1300.0)
    # no new pulse in a period (a watchdog reset left the pins as inputs): the counts stay
    chip.run_until = lambda cycle: None  # type: ignore[method-assign]
    w.step()
    assert w.vehicles["quad1"].pulses_us == (1000.0,) * 4
    chip.state = "crashed"
    w.step()
    assert w.vehicles["quad1"].pulses_us == (1000.0,) * 4


def test_a_level_vehicle_on_the_ground_feels_one_g_up_on_the_sensor_z() -> None:
    w, chip, ob = _fake_world()
    for _ in range(5):
        w.step()
    accel, _gyro, _ = chip.samples[-1]
    assert np.linalg.norm(accel) == pytest.approx(9.81, rel=0.01)
    assert accel[2] > 9.7  # sensor z = −FRD z: up, at rest
    assert ob.last_imu is not None and w.vehicles["quad1"].last_imu == ob.last_imu


def test_status_comes_from_the_chips_own_telemetry() -> None:
    _, chip, ob = _fake_world()
    assert ob.status(0.5).mode is AutopilotMode.CALIBRATING
    assert ob.status(0.5).calibration_remaining_s == pytest.approx(1.5)
    comms = ob.comms(FirmwareConfig())
    chip.tx = v2.encode(_telemetry(VehicleMode.DISARMED))
    assert comms.outgoing(1.0) == v2.encode(_telemetry(VehicleMode.DISARMED))
    st = ob.status(1.0)
    assert st.mode is AutopilotMode.DISARMED and st.failsafe_stage is FailsafeStage.NONE
    assert st.attitude == pytest.approx((0.01, -0.02, 0.3), abs=1e-3) and st.last_seq == 5
    assert comms.counters.frames_ok == 7 and comms.counters.frames_bad == 1
    assert comms.receive(1.0, b"\x01\x02") == b"" and chip.rx == b"\x01\x02"
    with pytest.raises(ValueError, match="v2"):
        ob.comms(FirmwareConfig(protocol="v1"))
    ob.close()
    assert chip.closed


def test_threads_do_not_change_the_result() -> None:
    runs = []
    for threaded in (False, True):
        w, chip, ob = _fake_world(threaded)
        for _ in range(50):
            w.step()
        runs.append((chip.runs, chip.samples, w.vehicles["quad1"].state.copy()))
        ob.close()
    assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
    assert np.array_equal(runs[0][2], runs[1][2])


# -- the real ELF under simavr ------------------------------------------------------------------
@pytest.fixture(scope="module")
def test_elf() -> Path:
    build = pytest.importorskip("firmware_emu.hil.build")
    pytest.importorskip("firmware_emu.hil.chip")
    return Path(build.short_calibration_elf())


def _twin_and_elf_hover(elf: Path, seed: int) -> tuple[object, object]:
    from firmware_emu.scenarios import get_scenario
    from firmware_emu.sim.runner import SimConfig, run_scenario

    spec = get_scenario("hover")
    # The test ELF calibrates 2 s after boot instead of 40 s (one build constant). The IMU
    # model's bias settles in 30-40 s (THESIS-NOTES §6): calibrated at 2 s, twin and ELF alike
    # would subtract an unsettled bias and drift off the hover limits. So the IMU settles in
    # proportion (0.8-1 s, the same bias sizes): the calibration sees a settled bias, as the
    # flight ELF's 40 s one does with the thesis's settling.
    imu = dataclasses.replace(spec.imu, settle_time_min_s=0.8, settle_time_max_s=1.0)
    spec = dataclasses.replace(spec, calibration_s=TEST_CAL_S, imu=imu)
    cfg = SimConfig(seed=seed)
    twin = run_scenario(spec, cfg)
    chip = run_scenario(spec, cfg, onboard=chip_onboard(elf, calibration_delay_s=TEST_CAL_S))
    return twin, chip


@pytest.mark.slow
def test_lockstep_hover_by_the_elf_passes_the_twins_criteria_and_tracks_the_twin(
    test_elf: Path,
) -> None:
    twin, chip = _twin_and_elf_hover(test_elf, seed=3)
    print("\n" + chip.result.report())  # type: ignore[attr-defined]
    assert twin.result.passed  # type: ignore[attr-defined]
    assert chip.result.passed, chip.result.report()  # type: ignore[attr-defined]
    d = difference(twin, chip)
    print("ELF vs twin, hover seed 3: " + ", ".join(f"{k} {v:.4f}" for k, v in d.items()))
    # Measured (seed 3): position RMS 0.0155 m, max 0.019 m; roll/pitch RMS 0.11 deg, max
    # 0.30 deg; bounds ~3x that. The difference is mostly a steady 1.5-2 cm offset: the ELF's
    # complementary filter (tau = 1 s) starts on the power-up bias and has converged only
    # ~2 tau by the test ELF's 2 s calibration, so it calibrates ~0.2 deg off the settled bias,
    # and the station's PD (no integrator) holds g * 0.2 deg / kp ~ 1.7 cm off. Timing: the
    # ELF's setup() (MPU start-up delays) and 10 Hz telemetry arm it 0.31 s later than the
    # twin (compared in flight time); its pulses come from a DRDY-triggered loop, float32.
    assert d["pos_rms_m"] < 0.05 and d["pos_max_m"] < 0.06
    assert d["att_rms_deg"] < 0.35 and d["att_max_deg"] < 1.0


class _Bench:
    """One ELF vehicle in a world, its lockstep link, stepped by hand (the contract tests)."""

    def __init__(self, elf: Path) -> None:
        self.world = World(rng=np.random.default_rng(5))
        self.world.add_vehicle(
            "quad1",
            HORC250,
            imu_params=ImuParams(),
            onboard=chip_onboard(elf, calibration_delay_s=TEST_CAL_S),
        )
        self.v = self.world.vehicles["quad1"]
        self.link = LockstepLink(self.v.onboard, LinkSetup(), np.random.default_rng(6))
        self.acks: list[tuple[float, CommandAck]] = []
        self.tlm: list[Telemetry] = []
        self.pulses: list[tuple[float, tuple[float, ...]]] = []

    def step(self) -> None:
        t = self.world.t
        for m in self.link.tick(t):
            if isinstance(m, CommandAck):
                self.acks.append((t, m))
            else:
                self.tlm.append(m)
        self.world.step()
        self.pulses.append((t, self.v.pulses_us))

    def run(self, seconds: float, each: Callable[[float], None] | None = None) -> None:
        end = self.world.t + seconds
        while self.world.t < end - 1e-9:
            if each is not None:
                each(self.world.t)
            self.step()

    def until(self, cond: Callable[[], bool], timeout_s: float) -> None:
        end = self.world.t + timeout_s
        while not cond():
            assert self.world.t < end, "condition not met in simulated time"
            self.step()

    def close(self) -> None:
        self.v.onboard.close()


@pytest.fixture
def bench(test_elf: Path) -> Iterator[_Bench]:
    b = _Bench(test_elf)
    yield b
    b.close()


def _streamer(b: _Bench, thrust: float) -> Callable[[float], None]:
    seq = [0]

    def each(t: float) -> None:
        if round(t / 0.005) % 10 == 0:  # 20 Hz, as the station
            seq[0] += 1
            b.link.send(t, Setpoint(0.0, 0.0, 0.0, thrust, 0.0, seq[0] & 0xFF))

    return each


def _arm(b: _Bench) -> None:
    b.until(lambda: b.v.onboard.status(b.world.t).mode is AutopilotMode.DISARMED, 10.0)
    b.run(0.2, _streamer(b, 1000.0))
    n = len(b.acks)
    b.link.send(b.world.t, Command(CommandKind.ARM, seq=1))
    b.until(lambda: len(b.acks) > n, 1.0)
    assert b.acks[-1][1].kind is CommandKind.ARM and b.acks[-1][1].accepted


@pytest.mark.slow
def test_arming_is_refused_during_calibration(bench: _Bench) -> None:
    bench.run(0.5)  # setup() done (the MPU's start-up delays), calibrating for 2 s
    assert bench.v.onboard.status(bench.world.t).mode is AutopilotMode.CALIBRATING
    bench.link.send(bench.world.t, Command(CommandKind.ARM, seq=1))
    bench.until(lambda: bool(bench.acks), 1.0)
    t, ack = bench.acks[0]
    assert ack.kind is CommandKind.ARM and not ack.accepted, ack
    assert t < TEST_CAL_S
    assert all(_off(p) for _, p in bench.pulses)


@pytest.mark.slow
def test_link_loss_failsafe_stages_at_half_and_two_seconds(bench: _Bench) -> None:
    _arm(bench)
    bench.run(1.0, _streamer(bench, 1300.0))
    t_stop = bench.world.t
    n_tlm = len(bench.tlm)
    bench.run(2.5)  # no uplink bytes
    after = bench.tlm[n_tlm:]
    last = after[0].last_seq_t  # the vehicle clock of the last set point applied
    assert last is not None and all(m.last_seq_t == last for m in after)
    descend = [m.t for m in after if m.failsafe is Failsafe.LEVEL_DESCEND]
    off = [m.t for m in after if m.failsafe is Failsafe.MOTORS_OFF]
    assert descend and off, [(m.t, m.failsafe) for m in after]
    print(f"\nlast set point at {last:.4f} s; level-descend seen {descend[0] - last:.4f} s, "
          f"motors-off {off[0] - last:.4f} s after it (telemetry)")  # fmt: skip
    # telemetry comes at 10 Hz: a stage shows within 0.1 s of its deadline
    assert 0.5 <= descend[0] - last <= 0.6 + 1e-6
    assert 2.0 <= off[0] - last <= 2.1 + 1e-6
    assert not after[-1].armed
    # the pulses (200 Hz): motors off 2 s after the last set point, to within one period
    # (vehicle clock = world time: the chip boots at t = 0)
    t_off = next(t for t, p in bench.pulses if t > t_stop and _off(p))
    print(f"pulses off {t_off - last:.4f} s after the last set point")
    assert 2.0 - 0.01 <= t_off - last <= 2.0 + 0.015


@pytest.mark.slow
def test_kill_stops_the_motors_at_once(bench: _Bench) -> None:
    _arm(bench)
    stream = _streamer(bench, 1300.0)
    bench.run(0.5, stream)
    assert not _off(bench.pulses[-1][1])
    t_kill = bench.world.t
    bench.link.send(t_kill, Command(CommandKind.KILL, seq=2))
    n = len(bench.acks)
    bench.run(0.2, stream)  # set points keep coming: kill still wins
    t_off = next(t for t, p in bench.pulses if t >= t_kill and _off(p))
    print(f"\nkill sent at {t_kill:.3f} s, motors off {1e3 * (t_off - t_kill):.1f} ms later")
    # the frame's bytes at 19200 baud (~10 ms) and the link's latency, then the next loop
    assert t_off - t_kill < 0.05, t_off - t_kill
    assert any(a.kind is CommandKind.KILL and a.accepted for _, a in bench.acks[n:])
    assert all(_off(p) for t, p in bench.pulses if t > t_off)


# -- real time, over a pty ---------------------------------------------------------------------
class _Lines:
    """A subprocess's output, line by line, each wait bounded (no buffered reader in between)."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        self.fd = proc.stdout.fileno()
        self.buf = b""
        self.seen: list[str] = []

    def until(self, line: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while line not in self.seen:
            left = deadline - time.monotonic()
            assert left > 0, f"no {line!r} from firmware-emu serve: {self.seen}"
            r, _, _ = select.select([self.fd], [], [], left)
            if r:
                chunk = os.read(self.fd, 4096)
                assert chunk, f"firmware-emu serve ended: {self.seen}"
                self.buf += chunk
                *done, self.buf = self.buf.split(b"\n")
                self.seen += [x.decode().strip() for x in done]

    def rest(self, proc: subprocess.Popen[bytes]) -> str:
        out, _ = proc.communicate(timeout=30)
        return "\n".join(self.seen) + (self.buf + (out or b"")).decode()


@pytest.mark.slow
def test_serve_firmware_real_time_telemetry_over_a_pty(test_elf: Path, tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "firmware_emu", "serve", "--firmware", str(test_elf),
           "--vehicles", "1", "--link-dir", str(tmp_path / "links"), "--log",
           str(tmp_path / "emu.mcap"), "--duration", "600"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    lines = _Lines(proc)
    try:
        lines.until("ready", 60.0)
        fd = os.open(tmp_path / "links" / "quad1", os.O_RDWR | os.O_NOCTTY)
        dec = codec_for("v2", "ground").decoder
        assert dec is not None
        modes: list[VehicleMode] = []
        deadline = time.monotonic() + 60.0  # a bound on this wait, not a flight length
        while VehicleMode.DISARMED not in modes:
            assert time.monotonic() < deadline, f"no DISARMED telemetry; saw {modes}"
            r, _, _ = select.select([fd], [], [], 1.0)
            if r:
                for m in dec.feed(os.read(fd, 4096)):
                    if isinstance(m, Telemetry):
                        modes.append(m.mode)
        assert modes[0] is VehicleMode.CALIBRATING  # then its 2 s calibration ends
        os.close(fd)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out = lines.rest(proc)
        except subprocess.TimeoutExpired:
            proc.kill()
            out = lines.rest(proc)
    assert proc.returncode == 0, out
    assert "stopped at t" in out


def test_a_bad_elf_is_refused_before_anything_starts(tmp_path: Path) -> None:
    pytest.importorskip("firmware_emu.hil.chip")
    bad = tmp_path / "not.elf"
    bad.write_bytes(b"\x7fELF" + b"\0" * 60)
    sim = ["sim", "hover", "--out", str(tmp_path / "x.mcap"), "--quiet"]
    serve = ["serve", "--link-dir", str(tmp_path / "l"), "--log", str(tmp_path / "s.mcap")]
    for argv in (sim, serve):
        for elf in (bad, tmp_path / "missing.elf"):
            r = subprocess.run([sys.executable, "-m", "firmware_emu", *argv, "--firmware",
                                str(elf)], capture_output=True, text=True, timeout=60)  # fmt: skip
            assert r.returncode == 2, r.stderr
            assert str(elf.name) in r.stderr or "ELF" in r.stderr, r.stderr
            assert not (tmp_path / "x.mcap").exists() and not (tmp_path / "s.mcap").exists()
            assert not (tmp_path / "l").exists()
