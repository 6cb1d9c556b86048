"""`firmware-emu serve` as a real subprocess, driven over its pty with pyserial and protocol v2.

Times are judged on the emulator's own clock (the telemetry's ``t``), with generous bounds.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import serial

from groundstation.mcaplog.reader import summary
from groundstation.mocap.mavlink import MocapDecoder
from groundstation.protocol import v2
from groundstation.protocol.messages import (
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import ground_decoder

pytestmark = pytest.mark.slow  # the real `firmware-emu serve` subprocess in real time
CAL_S = 8.0  # the emulator's calibration delay [s]

BIN = Path(sys.executable).parent
HOVER_US = 1613.0  # HORC250 hover pulse


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Station:
    """A minimal ground side: encodes set points and commands, decodes telemetry and acks."""

    def __init__(self, port: serial.Serial) -> None:
        self.port = port
        self.dec = ground_decoder()
        self.telemetry: list[Telemetry] = []
        self.acks: list[CommandAck] = []
        self.seq = 0

    def pump(
        self,
        seconds: float,
        each: Callable[[], None] | None = None,
        rate_hz: float = 20,
        until: Callable[[], bool] | None = None,
    ) -> None:
        """Read (and send with ``each``) for ``seconds``, or until ``until()`` holds."""
        end = time.monotonic() + seconds
        next_send = time.monotonic()
        while time.monotonic() < end and not (until is not None and until()):
            if each is not None and time.monotonic() >= next_send:
                each()
                next_send += 1.0 / rate_hz
            data = self.port.read(4096)
            for m in self.dec.feed(data):
                if isinstance(m, Telemetry):
                    self.telemetry.append(m)
                elif isinstance(m, CommandAck):
                    self.acks.append(m)
            time.sleep(0.005)

    def setpoint(self, roll: float = 0.0, thrust_us: float = 1100.0) -> None:
        self.seq = (self.seq + 1) & 0xFFFF
        sp = Setpoint(roll=roll, pitch=0.0, yaw=0.0, thrust_us=thrust_us, yaw_mocap=0.0,
                      seq=self.seq)  # fmt: skip
        self.port.write(v2.encode(sp))

    def command(self, kind: CommandKind) -> CommandAck:
        self.seq = (self.seq + 1) & 0xFFFF
        n = len(self.acks)
        self.port.write(v2.encode(Command(kind, seq=self.seq)))
        self.pump(3.0, until=lambda: len(self.acks) > n)
        assert len(self.acks) > n, "no acknowledgement within 3 s"
        return self.acks[-1]


@pytest.fixture()
def emulator(tmp_path: Path) -> Iterator[tuple[subprocess.Popen[str], Station, Path, int]]:
    mport = _free_udp_port()
    log = tmp_path / "emu.mcap"
    proc = subprocess.Popen(
        [str(BIN / "firmware-emu"), "serve", "--calibration-s", str(CAL_S), "--log", str(log),
         "--link-dir", str(tmp_path / "links"), "--mocap-port", str(mport)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdout is not None
    lines = []
    for line in proc.stdout:
        lines.append(line.strip())
        if line.strip() == "ready":
            break
    path = lines[0].split()[1]
    assert (tmp_path / "links" / "quad1").resolve() == Path(path).resolve()
    port = serial.Serial(str(tmp_path / "links" / "quad1"), 19200, timeout=0)
    try:
        yield proc, Station(port), log, mport
    finally:
        port.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=20)


def test_calibration_arming_setpoints_garbage_and_failsafe_over_a_pty(
    emulator: tuple[subprocess.Popen[str], Station, Path, int],
) -> None:
    proc, st, log, mport = emulator
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", mport))
    sock.settimeout(2.0)

    # -- calibrating: LED on, countdown decreasing; arming refused ---------------------
    # (the calibration long enough that a loaded machine's slow start still sees it)
    def calibrating() -> list[Telemetry]:
        return [m for m in st.telemetry if m.mode is VehicleMode.CALIBRATING]

    st.pump(10.0, until=lambda: len(calibrating()) >= 4)
    cal = calibrating()
    assert len(cal) >= 3 and all(m.led_on for m in cal)
    rem = [m.calibration_remaining_s for m in cal]
    assert rem[0] > rem[-1] > 0.0 and rem[0] <= CAL_S + 1.5
    ack = st.command(CommandKind.ARM)
    assert not ack.accepted and "calibrat" in ack.reason.lower()
    # -- wait (streaming idle set points) for calibration to finish, then arm ----------
    st.pump(CAL_S + 10.0, st.setpoint, until=lambda: st.telemetry[-1].mode is VehicleMode.DISARMED)
    assert st.telemetry[-1].mode is VehicleMode.DISARMED and not st.telemetry[-1].led_on
    ack = st.command(CommandKind.ARM)
    assert ack.accepted, ack
    # -- fly: climb with a 5° roll; telemetry echoes our sequence numbers --------------
    t_armed = st.telemetry[-1].t

    def climbed_2s() -> bool:
        return st.telemetry[-1].t - t_armed > 2.0

    st.pump(10.0, lambda: st.setpoint(roll=math.radians(5.0), thrust_us=HOVER_US + 40),
            until=climbed_2s)  # fmt: skip
    last = st.telemetry[-1]
    assert last.armed and last.failsafe is Failsafe.NONE
    assert last.last_seq is not None and st.seq - last.last_seq <= 3
    assert last.attitude[0] == pytest.approx(math.radians(5.0), abs=math.radians(1.5))
    assert max(last.pulses_us) > HOVER_US
    # motion capture sees it off the ground
    frames = MocapDecoder().feed(sock.recv(1024))
    assert frames and frames[0][0] == 1
    # -- garbage is counted and dropped, flight goes on --------------------------------
    bad_before = st.telemetry[-1].frames_bad + st.telemetry[-1].bytes_skipped
    st.port.write(bytes(range(256)) * 2)
    t_garbage = st.telemetry[-1].t
    st.pump(5.0, lambda: st.setpoint(thrust_us=HOVER_US),
            until=lambda: st.telemetry[-1].t - t_garbage > 0.5)  # fmt: skip
    after = st.telemetry[-1]
    assert after.frames_bad + after.bytes_skipped > bad_before
    assert after.armed and after.failsafe is Failsafe.NONE
    # -- silence: stage 1 after 0.5 s, stage 2 after 2 s (on the vehicle's clock) ------
    n0 = len(st.telemetry)
    st.pump(10.0, until=lambda: st.telemetry[-1].failsafe is Failsafe.MOTORS_OFF)
    st.pump(0.3)
    silent = st.telemetry[n0:]
    t_last = silent[0].last_seq_t
    assert t_last is not None
    t1 = next(m.t for m in silent if m.failsafe is Failsafe.LEVEL_DESCEND)
    t2 = next(m.t for m in silent if m.failsafe is Failsafe.MOTORS_OFF)
    assert 0.45 <= t1 - t_last <= 0.75
    assert 1.95 <= t2 - t_last <= 2.3
    assert not silent[-1].armed and max(silent[-1].pulses_us) <= 1000.0
    # -- SIGTERM: clean stop, complete log with the raw bytes --------------------------
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 0
    s = summary(log)
    assert s.complete
    for topic in ("/quad1/serial/rx", "/quad1/serial/tx", "/quad1/truth/state", "/quad1/link"):
        assert s.channels[topic].count > 0, topic
    sock.close()
    assert not os.path.exists(Path(log).parent / "links" / "quad1")


@pytest.mark.timeout(90)
def test_serve_reset_cause_watchdog_reaches_the_operator_as_one_event(tmp_path: Path) -> None:
    """`serve --reset-cause watchdog` boots as after a hang; the runtime (its own process,
    over the pty) says so once, as an error, and the vehicle panel's view carries it."""
    from groundstation.headless.run import run_script
    from groundstation.headless.script import parse_script
    from groundstation.runtime.emulator import Emulator, EmulatorOptions
    from groundstation.runtime.process import RuntimeProcess

    emu = Emulator(EmulatorOptions(vehicles=1, calibration_s=1.0, log=tmp_path / "emu.mcap",
                                   extra=["--reset-cause", "watchdog"]))  # fmt: skip
    emu.start()
    client = RuntimeProcess(emu.runtime_options(tmp_path / "gs.mcap"))
    script = "wait ready quad1 timeout=30\nsleep 1\n"
    try:
        res = run_script(parse_script(script, "reset"), client, emu, out=lambda _: None)
    finally:
        client.stop()
        emu.close()
    assert res.ok
    resets = [e for e in res.events if "reset by" in e.message]
    assert [(e.level, e.message) for e in resets] == [
        ("error", "quad1: vehicle reset by its watchdog (the firmware hung)")
    ]
    assert res.snapshot is not None and res.snapshot.vehicles[0].reset_cause == "WATCHDOG"
