"""The AVR build: ELF and HEX with Debian's gcc-avr/avr-libc/arduino-core-avr, the size report
and its budget, the cycle budget under simavr, and generated headers that match the Python.

The toolchain tests skip when the toolchain is missing (a developer machine without it);
CI installs it (.ci/apt-firmware.txt), so there they run.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import qlcore

from tests.support.paths import ROOT

FIRMWARE = ROOT / "firmware"
ARDUINO = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino")
HAVE_AVR = shutil.which("avr-gcc") is not None and ARDUINO.is_dir()
HAVE_SIMAVR = shutil.which("simavr") is not None
needs_avr = pytest.mark.skipif(not HAVE_AVR, reason="gcc-avr / arduino-core-avr not installed")


def make(*args: str) -> subprocess.CompletedProcess[str]:
    return qlcore.make(*args, check=False)  # one make at a time in the shared build tree


def test_generated_headers_match_the_python_reference() -> None:
    r = subprocess.run(
        [sys.executable, str(FIRMWARE / "tools" / "gen_headers.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr


@pytest.mark.slow  # builds the AVR firmware
@needs_avr
def test_firmware_builds_and_reports_its_size_within_budget() -> None:
    r = make("firmware")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert re.search(r"text\s+data\s+bss\s+dec\s+hex\s+filename", r.stdout)
    m = re.search(r"flash: (\d+) bytes of budget (\d+)", r.stdout)
    ram = re.search(r"RAM:\s+(\d+) bytes of budget (\d+)", r.stdout)
    assert m and ram, r.stdout
    assert int(m.group(1)) <= int(m.group(2)) <= 65536
    assert int(ram.group(1)) <= int(ram.group(2)) <= 4096
    for ext in ("elf", "hex"):
        assert (FIRMWARE / "build" / "avr" / f"quadlink_apm.{ext}").stat().st_size > 0


@pytest.mark.slow  # builds the AVR firmware
@needs_avr
def test_the_size_budget_fails_the_build() -> None:
    assert make("firmware").returncode == 0
    r = make("size", "FLASH_BUDGET=4096")
    assert r.returncode != 0
    assert "over its size budget" in r.stdout


@pytest.mark.slow  # builds and runs under simavr
@needs_avr
@pytest.mark.skipif(not HAVE_SIMAVR, reason="simavr not installed")
def test_one_iteration_fits_half_the_200_hz_period_under_simavr() -> None:
    r = make("cycles")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    m = re.search(r"max\s+(\d+) cycles\s+([\d.]+) %", r.stdout)
    assert m, r.stdout
    assert int(m.group(1)) <= 40_000  # 50 % of 80,000 cycles at 16 MHz / 200 Hz
    assert "delay_cycles(10000) -> 10000" in r.stdout  # the timing method checked itself
    assert "cycle budget OK" in r.stdout


def _bench_on_the_host() -> dict[str, float]:
    """firmware/bench/cycles_main.cpp's run, replayed on the host build of the same core."""
    import struct
    from dataclasses import replace

    from firmware_emu.autopilot.params import autopilot_params_for
    from firmware_emu.physics.vehicles import HORC250
    from groundstation.protocol import v2

    rng = 12345

    def rnd(span: int) -> int:
        nonlocal rng
        rng = (rng * 1664525 + 1013904223) & 0xFFFFFFFF
        return ((rng >> 16) % (2 * span + 1)) - span

    params = replace(
        autopilot_params_for(HORC250), calibration_delay_s=0.02, calibration_window_s=0.02
    )
    fw = qlcore.CoreFirmware(params, "v2", 1000)
    est = qlcore.Estimator(1.0)
    has_yaw = False

    def iteration(t: int, frame: bytes, raw: list[int]) -> None:
        nonlocal has_yaw
        est.integrate_yaw(not has_yaw)
        out = est.update(raw, 0.005)
        fw.receive(t, frame)
        has_yaw = has_yaw or fw.status(t).has_seq
        fw.outgoing(t)
        fw.step(t, out[:6], out[6:10])

    def frame(f: tuple[int, ...], seq: int) -> bytes:
        return v2.build_frame(v2.MsgId.SETPOINT, seq, struct.pack("<hhhHh", *f))

    t = 1000
    raw = [0, 0, 4096, 0, 0, 0, 0]
    for _ in range(20):
        iteration(t, frame((0, 0, 0, 11000, 0), 0), raw)
        t += 5000
    fw.receive(t, v2.build_frame(v2.MsgId.COMMAND, 1, bytes([1])))
    for i in range(400):
        f = (rnd(2500), rnd(2500), rnd(18000), 15000 + rnd(3000), rnd(18000))
        raw = [rnd(400) + (4096 if k == 2 else 0) for k in range(7)]
        iteration(t, frame(f, i & 0xFF), raw)
        t += 5000
    s = fw.status(t)
    return {
        **{f"p{k}_mus": s.pulses_us[k] * 1000 for k in range(4)},
        **{f"i{k}_mus": s.integrators_us[k] * 1000 for k in range(3)},
        "roll_urad": s.attitude[0] * 1e6,
        "pitch_urad": s.attitude[1] * 1e6,
        "yaw_urad": s.attitude[2] * 1e6,
        "loops": s.loop_count,
    }


@pytest.mark.slow  # builds and runs under simavr
@needs_avr
@pytest.mark.skipif(not HAVE_SIMAVR, reason="simavr not installed")
def test_the_avr_build_computes_what_the_host_build_computes() -> None:
    """The differential tests check the host build of the core; this checks that the AVR
    build (avr-libc's float routines, 8-bit integer promotion, 16-bit int) computes the same
    420 iterations under simavr: pulses and integrators to 0.01 µs, angles to 1 µrad."""
    import importlib.util

    assert make("bench").returncode == 0
    spec = importlib.util.spec_from_file_location("fwc", ROOT / "benchmarks" / "firmware_cycles.py")
    assert spec and spec.loader
    fwc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fwc)
    avr = fwc.run_simavr(FIRMWARE / "build" / "avr" / "bench.elf")
    host = _bench_on_the_host()
    assert avr["loops"] == host["loops"] == 420 and avr["frames_ok"] == 421
    for k, v in host.items():
        tol = 10 if k.endswith("_mus") else 2  # 0.01 µs; 2 µrad (printed rounded)
        assert abs(avr[k] - v) <= tol, (k, avr[k], v)
