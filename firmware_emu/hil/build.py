"""Building the board harness and the test ELF on demand (``make -C firmware hil``).

As ``firmware/host/qlcore/lib.py`` does for the host library: ``make`` runs under the build
tree's file lock (pytest-xdist workers and several chips share it).
"""

from __future__ import annotations

import fcntl
import os
import subprocess
from pathlib import Path

from firmware_emu.hil.errors import HarnessBuildError

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
LIB = FIRMWARE / "build" / "host" / "libqlhil.so"
FLIGHT_ELF = FIRMWARE / "build" / "avr" / "quadlink_apm.elf"
TEST_ELF = FIRMWARE / "build" / "avr-hil" / "quadlink_apm.elf"


def make(
    *args: str, firmware: Path = FIRMWARE, check: bool = True
) -> subprocess.CompletedProcess[str]:
    """``make -C firmware ARGS`` under the build tree's file lock (pytest-xdist workers and the
    host library's builds, `qlcore.lib.make`, share it); HarnessBuildError with make's output
    when it fails and `check`."""
    lock = firmware / "build" / ".make.lock"
    lock.parent.mkdir(parents=True, exist_ok=True)
    with open(lock, "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        r = subprocess.run(
            ["make", "-C", str(firmware), f"-j{os.cpu_count() or 2}", *args],
            capture_output=True,
            text=True,
            env={**os.environ, "MAKEFLAGS": ""},
            timeout=900,
        )
    if check and r.returncode != 0:
        raise HarnessBuildError(
            f"make {' '.join(args)} failed:\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}"
        )
    return r


def build_lib() -> Path:
    """Build (or bring up to date) libqlhil.so; returns its path."""
    make("hil")
    return LIB


def flight_elf() -> Path:
    """The flight ELF exactly as ``make firmware`` builds it for flashing."""
    make("firmware")
    return FLIGHT_ELF


def short_calibration_elf() -> Path:
    """The flight ELF with the shortened calibration (``make hil-test-elf``, one constant)."""
    make("hil-test-elf")
    return TEST_ELF
