"""A recorded run is a bit-exact regression test of the firmware twin (`firmware-emu replay`)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial

from firmware_emu.cli.main import main as emu_main
from firmware_emu.regression.rerun import parse_overrides, record_lockstep, replay_log
from groundstation.mcaplog.reader import read_messages
from groundstation.protocol import v2
from groundstation.protocol.messages import Command, CommandKind, Setpoint

BIN = Path(sys.executable).parent


def test_lockstep_recording_replays_bit_exact_and_a_gain_change_diverges(tmp_path: Path) -> None:
    log = tmp_path / "run.mcap"
    ticks = record_lockstep(log)
    (res,) = replay_log(log)
    assert res.ok and res.ticks == ticks
    pulses = [m.data["pulses_us"] for m in read_messages(log, ["/quad1/fw/trace"])]
    assert max(max(p) for p in pulses) > 1400.0  # it armed and flew: the test has teeth
    (bad,) = replay_log(log, overrides=parse_overrides(["rate_p_us=20.0,18.0,70.0"]))
    assert bad.divergence is not None and bad.divergence.output == "pulses_us"
    # first divergence: the first armed tick with a roll rate, not before the vehicle armed
    first_armed = next(i for i, p in enumerate(pulses, start=1) if max(p) > 1000.0)
    assert bad.divergence.tick >= first_armed
    assert bad.divergence.recorded == pulses[bad.divergence.tick - 1]


def test_cli_exit_status(tmp_path: Path, capsys: object) -> None:
    log = tmp_path / "run.mcap"
    record_lockstep(log, duration_s=3.0)
    assert emu_main(["replay", str(log)]) == 0
    assert "bit-exact" in capsys.readouterr().out  # type: ignore[attr-defined]
    assert emu_main(["replay", str(log), "--override", "rate_i_us=(50.0, 40.0, 150.0)"]) == 1
    assert "first divergence at tick" in capsys.readouterr().out  # type: ignore[attr-defined]
    assert emu_main(["replay", str(log), "--override", "no_such=1"]) == 2


@pytest.mark.slow  # the real `firmware-emu serve` subprocess in real time
def test_serve_log_replays_bit_exact(tmp_path: Path) -> None:
    """A real `firmware-emu serve` run over its pty, link model and all, then replayed."""
    log = tmp_path / "emu.mcap"
    links = tmp_path / "links"
    proc = subprocess.Popen(
        [str(BIN / "firmware-emu"), "serve", "--calibration-s", "0.3", "--log", str(log),
         "--link-dir", str(links), "--mocap-port", "0", "--duration", "4"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.strip() == "ready":
            break
    port = serial.Serial(str(links / "quad1"), 19200, timeout=0)
    try:
        t0 = time.monotonic()
        seq = 0
        armed = False
        while proc.poll() is None and time.monotonic() - t0 < 6.0:
            dt = time.monotonic() - t0
            seq += 1
            thrust = 1500.0 if dt > 2.2 else 1100.0
            out = v2.encode(Setpoint(0.03, 0.0, 0.0, thrust, 0.0, seq=seq))
            if dt > 1.8 and not armed:
                out += v2.encode(Command(CommandKind.ARM, seq=1))
                armed = True
            try:
                port.write(out)
                port.read(4096)
            except serial.SerialException:  # the emulator stopped (--duration)
                break
            time.sleep(0.05)
    finally:
        port.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=20)
    (res,) = replay_log(log)
    assert res.ok, res.divergence
    pulses = [m.data["pulses_us"] for m in read_messages(log, ["/quad1/fw/trace"])]
    assert res.ticks == len(pulses) > 400
    if max(max(p) for p in pulses) > 1100.0:  # armed (timing permitting): a gain change shows
        (bad,) = replay_log(log, overrides=parse_overrides(["rate_p_us=30,30,70"]))
        assert bad.divergence is not None
