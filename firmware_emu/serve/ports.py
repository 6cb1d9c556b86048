"""The operating-system side of `firmware-emu serve`: its serial ports (ptys or devices) and the
stop flag its signals set (its scheduling class: `groundstation.runtime.loop.apply_scheduling`,
at `EMULATOR_RT_PRIORITY`; the loop's timing record: loopstats.py). The loop itself is in
server.py.
"""

from __future__ import annotations

import contextlib
import os
import tty
from pathlib import Path
from typing import Any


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
