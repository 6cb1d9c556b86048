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

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "firmware" / "host"))

import qlcore

ROOT = Path(__file__).resolve().parent.parent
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


@needs_avr
def test_the_size_budget_fails_the_build() -> None:
    assert make("firmware").returncode == 0
    r = make("size", "FLASH_BUDGET=4096")
    assert r.returncode != 0
    assert "over its size budget" in r.stdout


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
