"""Helpers shared by the tests that fly the APM 2.6 ELF under simavr (tests/firmware_emu/hil/,
tests/system/): the test ELF, a scenario shortened to its calibration, ELF vs twin lockstep
runs and their trajectory difference, bounded waits on a subprocess's output."""

from __future__ import annotations

import dataclasses
import os
import re
import select
import subprocess
import time
from pathlib import Path
from typing import Any

import numpy as np

TEST_CAL_S = 2.0  # the test ELF's calibration (firmware/Makefile HIL_TEST_CAL_S)


HANG_MAGIC = b"QL-TEST-HANG"  # quadlink_apm.ino, compiled in only with -DQL_TEST_HANG
HANG_SYMBOL = "ql_test_hang_scan"


def _build() -> Any:
    import pytest

    build = pytest.importorskip("firmware_emu.hil.build")
    pytest.importorskip("firmware_emu.hil.chip")
    return build


def short_cal_elf() -> Path:
    """The short-calibration test ELF (``make -C firmware hil-test-elf``); skips without
    simavr's harness."""
    return Path(_build().short_calibration_elf())


def hang_elf() -> Path:
    """The test ELF plus the hang hook (``make -C firmware hil-hang-elf``: -DQL_TEST_HANG):
    the radio bytes `HANG_MAGIC` hang its loop()."""
    build = _build()
    build.make("hil-hang-elf")
    return build.FIRMWARE / "build" / "avr-hil-hang" / "quadlink_apm.elf"


def flight_elf() -> Path:
    """The flight ELF exactly as ``make firmware`` builds it."""
    return Path(_build().flight_elf())


def short_calibration(spec: Any, calibration_s: float = TEST_CAL_S) -> Any:
    """``spec`` with the test ELF's calibration, for the twin too, and the IMU bias settling in
    proportion (0.8-1 s, the same bias sizes): calibrated at 2 s, twin and ELF alike would
    otherwise subtract an unsettled bias (it settles in 30-40 s, THESIS-NOTES §6). The same
    change as test_vehicle.py's hover, so twin and ELF fly the same world."""
    imu = dataclasses.replace(spec.imu, settle_time_min_s=0.8, settle_time_max_s=1.0)
    return dataclasses.replace(spec, calibration_s=calibration_s, imu=imu)


def fly_twin_and_elf(
    spec: Any, elf: Path, seed: int, *, calibration_delay_s: float = TEST_CAL_S, **config: Any
) -> tuple[Any, Any, float, float]:
    """The same scenario and seed flown by the twin and by the ELF (one chip per vehicle, in
    parallel threads when there are several): (twin run, ELF run, twin wall s, ELF wall s).
    ``calibration_delay_s``: the ELF's (the test ELF's by default; 40 s for the flight ELF)."""
    from firmware_emu.hil.vehicle import chip_onboard
    from firmware_emu.sim.runner import SimConfig, run_scenario

    cfg = SimConfig(seed=seed, **config)
    t0 = time.monotonic()
    twin = run_scenario(spec, cfg)
    t1 = time.monotonic()
    onboard = chip_onboard(
        elf, threaded=len(spec.vehicles) > 1, calibration_delay_s=calibration_delay_s
    )
    chip = run_scenario(spec, cfg, onboard=onboard)
    t2 = time.monotonic()
    return twin, chip, t1 - t0, t2 - t1


def difference(twin: Any, chip: Any, vehicle: str = "quad1") -> dict[str, float]:
    """RMS and max position [m] and attitude [deg] difference of one vehicle over the flight,
    on the twin's flight-time samples (the chip's interpolated onto them)."""
    a = twin.recording.vehicles[vehicle]
    b = chip.recording.vehicles[vehicle]
    ta, tb = np.asarray(a.t), np.asarray(b.t)
    ya, yb = np.asarray(a.state), np.asarray(b.state)
    keep = (ta >= max(ta[0], tb[0])) & (ta <= min(ta[-1], tb[-1]))
    ta, ya = ta[keep], ya[keep]
    yb = np.column_stack([np.interp(ta, tb, yb[:, i]) for i in range(12)])
    dp = np.linalg.norm(ya[:, 0:3] - yb[:, 0:3], axis=1)
    da = np.degrees(np.abs(ya[:, 6:8] - yb[:, 6:8])).max(axis=1)  # roll, pitch
    dpsi = np.degrees(np.abs(np.angle(np.exp(1j * (ya[:, 8] - yb[:, 8])))))
    return {
        "pos_rms_m": float(np.sqrt(np.mean(dp**2))),
        "pos_max_m": float(dp.max()),
        "att_rms_deg": float(np.sqrt(np.mean(da**2))),
        "att_max_deg": float(da.max()),
        "yaw_max_deg": float(dpsi.max()),
    }


def criteria_table(twin: Any, chip: Any) -> tuple[str, list[str]]:
    """Per criterion: name, value on the twin and on the ELF, limit, pass/fail of each; and the
    criteria that fail on the ELF but pass on the twin."""
    rows = [f"{'criterion':44s} {'twin':>10s} {'ELF':>10s}  limit"]
    elf_only: list[str] = []
    by_name = {c.name: c for c in twin.result.criteria}
    for c in chip.result.criteria:
        tw = by_name.get(c.name)
        tv = "" if tw is None else f"{tw.value:10.4g} {'ok' if tw.ok else 'FAIL':4s}"
        rows.append(f"{c.name:44s} {tv:>15s} {c.value:10.4g} {'ok' if c.ok else 'FAIL':4s}"
                    f" {c.op} {c.limit:g}")  # fmt: skip
        if not c.ok and tw is not None and tw.ok:
            elf_only.append(c.name)
    return "\n".join(rows), elf_only


class Lines:
    """A subprocess's output, line by line, each wait bounded by its own timeout (no buffered
    reader in between)."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        assert proc.stdout is not None
        self.fd = proc.stdout.fileno()
        self.buf = b""
        self.seen: list[str] = []

    def _read(self, left: float) -> bool:
        r, _, _ = select.select([self.fd], [], [], max(0.0, left))
        if not r:
            return True
        chunk = os.read(self.fd, 4096)
        if not chunk:
            return False
        self.buf += chunk
        *done, self.buf = self.buf.split(b"\n")
        self.seen += [x.decode(errors="replace").rstrip() for x in done]
        return True

    def until(self, pattern: str, timeout_s: float) -> re.Match[str]:
        """The first line so far (or to come within ``timeout_s``) matching ``pattern``."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        checked = 0
        while True:
            for line in self.seen[checked:]:
                if m := rx.search(line):
                    return m
            checked = len(self.seen)
            left = deadline - time.monotonic()
            assert left > 0, f"no {pattern!r} within {timeout_s} s: {self.seen[-30:]}"
            assert self._read(left), f"the process ended before {pattern!r}: {self.seen[-30:]}"

    def rest(self, proc: subprocess.Popen[bytes], timeout_s: float = 30.0) -> str:
        out, _ = proc.communicate(timeout=timeout_s)
        return "\n".join(self.seen) + "\n" + (self.buf + (out or b"")).decode(errors="replace")


LATE_RE = re.compile(r"late", re.IGNORECASE)


def late_lines(text: str) -> list[str]:
    """The lines of an emulator's output that report late ticks (or behind schedule)."""
    return [line for line in text.splitlines() if LATE_RE.search(line) or "behind" in line]
