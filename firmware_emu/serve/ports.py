"""The operating-system side of `firmware-emu serve`: its serial ports (ptys or devices) and the
loop's timing report (its scheduling class: `groundstation.runtime.loop.apply_scheduling`, at
`EMULATOR_RT_PRIORITY`). Split out of serve.py; the loop
itself stays there.
"""

from __future__ import annotations

import contextlib
import os
import tty
from pathlib import Path
from typing import Any

import numpy as np


class Port:
    """One vehicle's end of the serial line: a pty we create, or a real device."""

    def __init__(self, name: str, device: str | None, baud: int, link_dir: Path) -> None:
        self.name = name
        self.serial: Any = None
        self.symlink: Path | None = None
        self.dropped = 0
        if device is None:
            master, slave = os.openpty()
            tty.setraw(slave)
            os.set_blocking(master, False)
            self.fd = master
            self._slave = slave  # kept open: reads on the master never see EIO
            self.path = os.ttyname(slave)
            link_dir.mkdir(parents=True, exist_ok=True)
            link = link_dir / name
            with contextlib.suppress(FileNotFoundError):
                link.unlink()
            link.symlink_to(self.path)
            self.symlink = link
        else:
            import serial

            self.serial = serial.serial_for_url(device, baudrate=baud, timeout=0)
            self.fd = -1
            self._slave = -1
            self.path = device

    def read(self) -> bytes:
        if self.serial is not None:
            return bytes(self.serial.read(4096))
        try:
            return os.read(self.fd, 4096)
        except (BlockingIOError, InterruptedError):
            return b""

    def write(self, data: bytes) -> None:
        if not data:
            return
        if self.serial is not None:
            self.serial.write(data)
            return
        try:
            n = os.write(self.fd, data)
            self.dropped += len(data) - n
        except BlockingIOError:  # nobody is reading: a serial line drops it too
            self.dropped += len(data)

    def close(self) -> None:
        if self.serial is not None:
            self.serial.close()
        else:
            for fd in (self.fd, self._slave):
                with contextlib.suppress(OSError):
                    os.close(fd)
        if self.symlink is not None:
            with contextlib.suppress(FileNotFoundError):
                self.symlink.unlink()


class StopFlag:
    """Set by SIGINT/SIGTERM: the loop ends at its next tick."""

    def __init__(self) -> None:
        self.flag = False

    def __call__(self, signum: int, frame: object) -> None:
        self.flag = True


LATE_S = 0.001  # a period off by more than this is a late tick in the report


def loop_report(
    periods: list[float],
    busy: list[float],
    dt: float,
    resyncs: int,
    cpu: list[float] | None = None,
) -> str:
    """The loop's period error (p50, p99, max) and why its late ticks were late.

    Tick i runs from ``periods[i - 1]`` to ``periods[i]`` (monotonic [s]) and works
    ``busy[i]`` of that before it sleeps (``busy[0]``: the first tick, before ``periods[0]``);
    ``cpu[i]`` is the thread CPU time it used. A period longer than dt + `LATE_S` is "work
    over budget" when the tick's work alone overran dt, otherwise "woke late": the tick's work
    fitted, and the sleep ended late (the scheduler ran something else, or another thread held
    the GIL).
    """
    per = np.diff(np.asarray(periods))
    err = np.abs(per - dt) * 1e3
    work = np.asarray(busy[1 : len(per) + 1])
    late = per > dt + LATE_S
    over = late & (work > dt - 1e-4)
    msg = (
        f"loop period error p50 {np.percentile(err, 50):.3f} ms, "
        f"p99 {np.percentile(err, 99):.3f} ms, max {err.max():.3f} ms over {len(err)} ticks, "
        f"{resyncs} resyncs; {int(late.sum())} late > {LATE_S * 1e3:g} ms "
        f"({int(over.sum())} work over budget, {int((late & ~over).sum())} woke late); "
        f"tick work p99 {np.percentile(np.asarray(busy) * 1e3, 99):.3f} ms"
    )
    if cpu:
        c = np.asarray(cpu) * 1e3
        msg += f", tick CPU p99 {np.percentile(c, 99):.3f} max {c.max():.3f} ms"
    return msg
