"""Serial links behind URLs (pyserial's `serial_for_url`), one per vehicle, reconnecting.

    /dev/ttyUSB0, /dev/pts/7, /tmp/quadlink-emu/quad1 (a symlink), socket://host:port, loop://

A thin shell: it opens, reads, writes and reopens; it decides nothing. Any error (the device
unplugged, the pty's other end closed, the TCP peer gone) closes the port and marks the link
lost; `service(now)` then tries to reopen the *same path* every `retry_s`, so a device that
comes back, or an emulator restarted behind the same stable symlink (a new /dev/pts/N), is
picked up by itself (but never a stale symlink whose pty number the kernel has given to
someone else: `stale_symlink`). Reads and writes never block: fd-backed ports are written with
`os.write` on the non-blocking descriptor and socket:// ports with `send` on the non-blocking
socket (pyserial's own `write` with `write_timeout=0` spins on EAGAIN), and bytes the port
cannot take are counted as dropped, as a serial line would lose them.
"""

from __future__ import annotations

import contextlib
import os
import socket
from dataclasses import dataclass
from typing import Any

import serial

CONNECTING, CONNECTED, LOST = "connecting", "connected", "lost"


@dataclass(frozen=True)
class LinkEvent:
    state: str  # the new state
    detail: str  # what happened, for the event log


def stale_symlink(path: str) -> str:
    """Why `path` must not be opened now ("" if it may be).

    A process killed with SIGKILL leaves its symlink to /dev/pts/N behind; the kernel soon
    gives that pty number to someone else's new pty, and opening the old symlink would connect
    to a stranger. A pty is always created before its symlink, so a pty node newer than the
    symlink (ctime > the link's mtime) means the symlink is stale: wait for it to be replaced.
    """
    if not path.startswith("/") or not os.path.islink(path):
        return ""
    try:
        target = os.path.realpath(path)
        if not target.startswith("/dev/pts/"):
            return ""
        if os.stat(target).st_ctime_ns > os.lstat(path).st_mtime_ns:
            return f"{path} is stale: {target} is newer than the symlink (waiting for a new one)"
    except OSError:
        return ""
    return ""


class Link:
    """One vehicle's port. `state` is "connecting" (never opened yet), "connected" or "lost"."""

    def __init__(self, url: str, baud: int = 19200, retry_s: float = 0.5) -> None:
        self.url = url
        self.baud = baud
        self.retry_s = retry_s
        self.port: Any = None
        self.state = CONNECTING
        self.reconnects = 0  # successful reopenings after a loss
        self.dropped = 0  # bytes the port would not take
        self.last_error = ""
        self._next_try = 0.0
        self._fd: int | None = None
        self._sock: socket.socket | None = None
        self._opened_once = False
        # (inode, mtime) of the symlink when it last led to a pty we opened: a pty that was
        # lost never comes back, so after a loss only a re-created symlink may be opened
        self._pty_symlink_id: tuple[int, int] | None = None

    # ----------------------------------------------------------------- lifecycle
    def service(self, now: float) -> LinkEvent | None:
        """Try to (re)open the port if it is closed and the retry time has come."""
        if self.port is not None or now < self._next_try:
            return None
        self._next_try = now + self.retry_s
        stale = stale_symlink(self.url) or self._not_replaced()
        if stale:
            self.last_error = stale
            return None
        try:
            port = serial.serial_for_url(self.url, baudrate=self.baud, timeout=0, do_not_open=True)
            port.open()
        except (serial.SerialException, OSError, ValueError) as e:
            msg = str(e)
            if msg != self.last_error:
                self.last_error = msg
            return None
        self.port = port
        fd = getattr(port, "fd", None)
        self._fd = fd if isinstance(fd, int) and fd >= 0 else None
        sock = getattr(port, "_socket", None)  # socket://: use the (non-blocking) socket
        self._sock = sock if isinstance(sock, socket.socket) else None
        with contextlib.suppress(AttributeError, serial.SerialException, OSError):
            port.reset_input_buffer()  # bytes from before (re)connection are stale
        if self._opened_once:
            self.reconnects += 1
        self._opened_once = True
        self._pty_symlink_id = self._symlink_id()
        self.state = CONNECTED
        self.last_error = ""
        return LinkEvent(CONNECTED, f"{self.url} opened" + self._resolved())

    def _symlink_id(self) -> tuple[int, int] | None:
        """Identity of the url's symlink if it leads to a pty, else None."""
        try:
            if not (self.url.startswith("/") and os.path.islink(self.url)):
                return None
            if not os.path.realpath(self.url).startswith("/dev/pts/"):
                return None
            st = os.lstat(self.url)
        except OSError:
            return None
        return (st.st_ino, st.st_mtime_ns)

    def _not_replaced(self) -> str:
        """Why a lost pty's symlink may not be reopened yet ("" if it may).

        The devpts node of a reused pty number does not always get a new ctime (seen here), so
        `stale_symlink` alone can be fooled; the symlink's own identity cannot.
        """
        if self.state != LOST or self._pty_symlink_id is None:
            return ""
        if self._symlink_id() == self._pty_symlink_id:
            return f"{self.url} is stale: the pty it led to was lost (waiting for a new symlink)"
        return ""

    def _resolved(self) -> str:
        if self.url.startswith("/") and os.path.islink(self.url):
            return f" ({os.path.realpath(self.url)})"
        return ""

    def fileno(self) -> int | None:
        """A descriptor to select() on, or None (loop://, or closed)."""
        if self.port is None:
            return None
        if self._fd is not None:
            return self._fd
        if self._sock is not None:
            return self._sock.fileno()
        try:
            fd = self.port.fileno()
        except (AttributeError, NotImplementedError, serial.SerialException, OSError):
            return None
        return fd if isinstance(fd, int) and fd >= 0 else None

    def _fail(self, now: float, what: str, e: BaseException) -> LinkEvent:
        self.last_error = f"{what}: {e}"
        self.close()
        self.state = LOST
        self._next_try = now + self.retry_s
        return LinkEvent(LOST, f"{self.url}: {self.last_error}")

    def close(self) -> None:
        if self.port is not None:
            with contextlib.suppress(Exception):
                self.port.close()
        self.port = None
        self._fd = None
        self._sock = None

    # ----------------------------------------------------------------- I/O
    def read(self, now: float) -> tuple[bytes, LinkEvent | None]:
        """Whatever has arrived (possibly b""); a LinkEvent if the port failed."""
        if self.port is None:
            return b"", None
        try:
            if self._fd is not None:
                chunks: list[bytes] = []
                while True:
                    try:
                        b = os.read(self._fd, 4096)
                    except BlockingIOError:
                        break
                    if not b:  # EOF: the other end is gone
                        if chunks:
                            break
                        raise serial.SerialException("end of file (other end closed)")
                    chunks.append(b)
                    if len(b) < 4096:
                        break
                return b"".join(chunks), None
            if self._sock is not None:
                try:
                    b = self._sock.recv(4096)
                except BlockingIOError:
                    return b"", None
                if not b:
                    raise serial.SerialException("connection closed by the peer")
                return b, None
            return bytes(self.port.read(4096)), None
        except (serial.SerialException, OSError) as e:
            return b"", self._fail(now, "read failed", e)

    def write(self, now: float, data: bytes) -> tuple[int, LinkEvent | None]:
        """Write without blocking; returns (bytes written, LinkEvent if the port failed)."""
        if not data:
            return 0, None
        if self.port is None:
            self.dropped += len(data)
            return 0, None
        try:
            if self._fd is not None:
                try:
                    n = os.write(self._fd, data)
                except BlockingIOError:
                    n = 0
            elif self._sock is not None:
                try:
                    n = self._sock.send(data)
                except BlockingIOError:
                    n = 0
            else:
                n = int(self.port.write(data) or 0)
        except serial.SerialTimeoutException:
            n = 0
        except (serial.SerialException, OSError) as e:
            self.dropped += len(data)
            return 0, self._fail(now, "write failed", e)
        self.dropped += len(data) - n
        return n, None
