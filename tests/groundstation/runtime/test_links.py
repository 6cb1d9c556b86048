"""Links behind URLs with real ptys, a real TCP socket and pyserial's loop://: reads, writes
that never block, loss detection, and reopening the same path (a stable symlink)."""

from __future__ import annotations

import os
import socket
import time
import tty
from pathlib import Path

from groundstation.runtime.links import CONNECTED, CONNECTING, LOST, Link, stale_symlink


def _pty() -> tuple[int, int, str]:
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    return master, slave, os.ttyname(slave)


def _read_until(link: Link, n: int, timeout: float = 2.0) -> bytes:
    got = b""
    end = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < end:
        data, ev = link.read(time.monotonic())
        assert ev is None, ev
        got += data
        time.sleep(0.002)
    return got


def test_loop_url_echoes_and_has_no_descriptor() -> None:
    link = Link("loop://")
    assert link.state == CONNECTING
    ev = link.service(0.0)
    assert ev is not None and ev.state == CONNECTED and link.state == CONNECTED
    assert link.write(0.0, b"\xa5hello")[0] == 6
    assert _read_until(link, 6) == b"\xa5hello"
    assert link.fileno() is None  # the runtime polls it instead of select()ing on it
    link.close()


def test_pty_behind_a_symlink_is_lost_and_reopened_on_the_new_pty(tmp_path: Path) -> None:
    m1, s1, path1 = _pty()
    sym = tmp_path / "quad1"
    sym.symlink_to(path1)
    link = Link(str(sym), retry_s=0.05)
    ev = link.service(0.0)
    assert ev is not None and path1 in ev.detail  # the resolved pty is named
    assert link.fileno() is not None
    os.write(m1, b"telemetry")
    assert _read_until(link, 9) == b"telemetry"
    n, ev = link.write(0.0, b"setpoint")
    assert n == 8 and ev is None and os.read(m1, 100) == b"setpoint"
    # the emulator dies: its end of the pty closes; the symlink dangles
    os.close(m1)
    os.close(s1)
    end = time.monotonic() + 2.0
    ev = None
    while ev is None and time.monotonic() < end:
        _, ev = link.read(time.monotonic())
    assert ev is not None and ev.state == LOST and link.state == LOST
    assert link.service(time.monotonic() + 1.0) is None  # nothing to open yet
    # the kernel hands the dead pty's number to a stranger: the old symlink must not be used
    m_x, s_x, path_x = _pty()
    if path_x == path1:
        assert link.service(time.monotonic() + 1.5) is None
        assert "stale" in link.last_error and link.state == LOST
    os.close(m_x)
    os.close(s_x)
    # ... and comes back on a new pty behind the same symlink
    m2, s2, path2 = _pty()
    sym.unlink()
    sym.symlink_to(path2)
    ev = link.service(time.monotonic() + 2.0)
    assert ev is not None and ev.state == CONNECTED and link.reconnects == 1
    os.write(m2, b"again")
    assert _read_until(link, 5) == b"again"
    link.close()
    for fd in (m2, s2):
        os.close(fd)


def test_writes_never_block_a_port_nobody_reads(tmp_path: Path) -> None:
    m, s, path = _pty()
    link = Link(path)
    link.service(0.0)
    t0 = time.monotonic()
    total = 0
    for _ in range(2000):  # ~2 MB into a pty whose other end never reads
        n, ev = link.write(0.0, b"x" * 1000)
        assert ev is None
        total += n
    assert time.monotonic() - t0 < 5.0  # no write blocked
    assert link.dropped > 0 and total + link.dropped == 2_000_000
    link.close()
    os.close(m)
    os.close(s)


def test_socket_url_reads_writes_and_notices_the_peer_leaving() -> None:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    port = srv.getsockname()[1]
    link = Link(f"socket://127.0.0.1:{port}", retry_s=0.05)
    assert link.service(0.0) is not None
    peer, _ = srv.accept()
    assert link.fileno() is not None
    link.write(0.0, b"up")
    assert peer.recv(10) == b"up"
    peer.sendall(b"down")
    assert _read_until(link, 4) == b"down"
    peer.close()
    end = time.monotonic() + 2.0
    ev = None
    while ev is None and time.monotonic() < end:
        _, ev = link.read(time.monotonic())
        time.sleep(0.005)
    assert ev is not None and ev.state == LOST and "closed" in ev.detail
    assert link.service(time.monotonic() + 1.0) is not None  # the server still listens
    assert link.reconnects == 1
    link.close()
    srv.close()


def test_a_missing_device_keeps_connecting_quietly(tmp_path: Path) -> None:
    link = Link(str(tmp_path / "no-such-tty"), retry_s=0.1)
    assert link.service(0.0) is None and link.state == CONNECTING
    assert "no-such-tty" in link.last_error or link.last_error
    assert link.service(0.05) is None  # not retried before retry_s
    assert link.write(0.0, b"abc") == (0, None) and link.dropped == 3


def test_a_symlink_older_than_its_pty_is_stale(tmp_path: Path) -> None:
    m, s, path = _pty()
    sym = tmp_path / "quad1"
    sym.symlink_to(path)
    assert stale_symlink(str(sym)) == ""  # made after its pty: fine
    os.utime(sym, (1.0, 1.0), follow_symlinks=False)  # as if left behind by a killed process
    assert "stale" in stale_symlink(str(sym))
    link = Link(str(sym))
    assert link.service(0.0) is None and "stale" in link.last_error
    assert stale_symlink(str(tmp_path / "missing")) == "" and stale_symlink("loop://") == ""
    os.close(m)
    os.close(s)
