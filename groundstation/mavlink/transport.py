"""The bridge's sockets, non-blocking, with the sender's address of every datagram.

Why not pymavlink's `mavutil` connections: its UDP link throws the sender's address away (the
bridge logs it with every command), and its `udpout` socket is bound to every interface, so
anyone on the network who finds the port can send into it. Here `udpout` is a connected UDP
socket (the kernel drops datagrams from any other sender) bound to loopback when its peer is
loopback, `udpin` binds to the URL's host only, and TCP sockets give their peer's address.

    open_transport(url) → UdpListen | UdpConnect | TcpListen | TcpConnect
        fileno()   what to select on
        recv()     [(bytes, "udp 127.0.0.1:54321"), …], never blocks, at most MAX_READS
                   reads and about MAX_BYTES
        send(b)    to the peer / every client heard lately (with signing: every client whose
                   messages passed, `admit`); errors counted (`write_errors`)
"""

from __future__ import annotations

import contextlib
import errno
import socket
import time
from collections.abc import Iterator
from typing import Any

from groundstation.mavlink.errors import MavlinkError
from groundstation.mavlink.exposure import BridgeUrl, parse_url

MAX_READS = 64  # reads per poll, and at most MAX_BYTES: a flood cannot hold the loop (the
MAX_BYTES = 2048  # rest waits in the kernel's buffer, which drops what overflows it)
UDP_MAX = 4096  # a longer datagram is cut (14 frames of the longest kind fit: no GCS sends more)
CLIENT_TIMEOUT_S = 10.0  # udpin: stop sending to a client silent this long (keep the newest)
AGAIN = (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED, errno.EINTR)

Received = tuple[bytes, str]  # (data, source "udp HOST:PORT")


def _family(host: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in host else socket.AF_INET


def _name(proto: str, addr: tuple[str, int] | tuple[str, int, int, int]) -> str:
    host = addr[0] if ":" not in addr[0] else f"[{addr[0]}]"
    return f"{proto} {host}:{addr[1]}"


def _datagrams(sock: socket.socket) -> Iterator[tuple[bytes, Any]]:
    """The datagrams waiting on a non-blocking socket, at most MAX_READS or MAX_BYTES a call
    (the bridge's poll stays bounded under a flood)."""
    total = 0
    for _ in range(MAX_READS):
        if total >= MAX_BYTES:
            return
        try:
            data, addr = sock.recvfrom(UDP_MAX)
        except OSError as e:
            if e.errno in AGAIN:
                return
            raise
        total += len(data)
        yield data, addr


class _Socket:
    sock: socket.socket | None
    write_errors: int = 0

    def admit(self, source: str) -> None:
        """`source` sent a message the bridge accepted (only udpin keeps a list: the rest
        talk to their one peer)."""

    def fileno(self) -> int | None:
        return None if self.sock is None else self.sock.fileno()

    def close(self) -> None:
        if self.sock is not None:
            with contextlib.suppress(OSError):
                self.sock.close()


class UdpListen(_Socket):
    """udpin: bound to the URL's host and port; sends to every client heard lately, or when
    `gated` (signing required) to those whose messages the bridge accepted (`admit`): a
    sender without the key hears nothing, and a spoofed datagram reflects no stream."""

    def __init__(self, u: BridgeUrl, gated: bool = False) -> None:
        self.sock = socket.socket(_family(u.host), socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((u.host, u.port))
        self.sock.setblocking(False)
        self.gated = gated
        self.clients: dict[tuple[str, int], float] = {}
        self.heard: dict[str, tuple[str, int]] = {}  # source name → address (the newest 64)

    def admit(self, source: str) -> None:
        addr = self.heard.get(source)
        if addr is not None:
            self.clients[addr] = time.monotonic()

    def recv(self) -> list[Received]:
        assert self.sock is not None
        out: list[Received] = []
        for data, addr in _datagrams(self.sock):
            name = _name("udp", addr)
            if not self.gated:
                self.clients[addr[:2]] = time.monotonic()
            elif name not in self.heard:
                if len(self.heard) >= 64:
                    del self.heard[next(iter(self.heard))]
                self.heard[name] = addr[:2]
            out.append((data, name))
        return out

    def send(self, data: bytes) -> None:
        assert self.sock is not None
        now = time.monotonic()
        newest = max(self.clients, key=self.clients.__getitem__, default=None)
        for addr, last in list(self.clients.items()):
            if now - last > CLIENT_TIMEOUT_S and addr != newest:
                del self.clients[addr]
                continue
            try:
                self.sock.sendto(data, addr)
            except OSError:
                self.write_errors += 1


class UdpConnect(_Socket):
    """udpout: a UDP socket connected to the peer (it hears nobody else), bound to loopback
    when the peer is loopback."""

    def __init__(self, u: BridgeUrl) -> None:
        self.sock = socket.socket(_family(u.host), socket.SOCK_DGRAM)
        if u.loopback:
            self.sock.bind(("::1" if ":" in u.host else "127.0.0.1", 0))
        self.sock.connect((u.host, u.port))
        self.sock.setblocking(False)
        self.peer = _name("udp", (u.host, u.port))

    def recv(self) -> list[Received]:
        assert self.sock is not None
        return [(data, _name("udp", addr)) for data, addr in _datagrams(self.sock)]

    def send(self, data: bytes) -> None:
        assert self.sock is not None
        try:
            self.sock.send(data)
        except OSError:  # ECONNREFUSED: no one listening yet
            self.write_errors += 1


class _Stream(_Socket):
    """A TCP connection's reading and writing (None while there is none)."""

    peer: str = ""

    def _read(self) -> list[Received]:
        assert self.sock is not None
        out: list[Received] = []
        total = 0
        for _ in range(MAX_READS):
            if total >= MAX_BYTES:
                break
            try:
                data = self.sock.recv(UDP_MAX)
            except OSError as e:
                if e.errno in AGAIN:
                    break
                data = b""
            if not data:  # closed by the peer
                self._lost()
                break
            total += len(data)
            out.append((data, self.peer))
        return out

    def _lost(self) -> None:
        self.close()
        self.sock = None

    def send(self, data: bytes) -> None:
        if self.sock is None:
            return
        try:
            self.sock.sendall(data)
        except OSError:
            self.write_errors += 1


class TcpListen(_Stream):
    """tcpin: listens on the URL's host; one client at a time (a newer one replaces it)."""

    def __init__(self, u: BridgeUrl) -> None:
        self.listener = socket.socket(_family(u.host), socket.SOCK_STREAM)
        self.listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.listener.bind((u.host, u.port))
        self.listener.listen(1)
        self.listener.setblocking(False)
        self.sock = None

    def fileno(self) -> int | None:
        return self.listener.fileno() if self.sock is None else self.sock.fileno()

    def recv(self) -> list[Received]:
        if self.sock is None:
            try:
                conn, addr = self.listener.accept()
            except OSError:
                return []
            conn.setblocking(False)
            self.sock, self.peer = conn, _name("tcp", addr)
        return self._read()

    def close(self) -> None:
        super().close()
        with contextlib.suppress(OSError):
            self.listener.close()


class TcpConnect(_Stream):
    """tcp: connects to the URL's host (at open; a lost connection is not reopened)."""

    def __init__(self, u: BridgeUrl) -> None:
        self.sock = socket.create_connection((u.host, u.port), timeout=2.0)
        self.sock.setblocking(False)
        self.peer = _name("tcp", (u.host, u.port))

    def recv(self) -> list[Received]:
        return [] if self.sock is None else self._read()


Transport = UdpListen | UdpConnect | TcpListen | TcpConnect


def open_transport(url: str, gated: bool = False) -> Transport:
    """The socket for `url` (see the module docstring; `gated`: see `UdpListen`); MavlinkError
    if it cannot be opened."""
    u = parse_url(url)
    try:
        if u.kind == "udpin":
            return UdpListen(u, gated)
        if u.kind == "udpout":
            return UdpConnect(u)
        if u.kind == "tcpin":
            return TcpListen(u)
        return TcpConnect(u)
    except OSError as e:
        raise MavlinkError(f"cannot open MAVLink link {url}: {e.strerror or e}") from None
