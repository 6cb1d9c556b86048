"""Motion-capture sources: the interface the runtime reads, and the emulator's UDP feed.

A `MocapSource` hands out `(vehicle name, MocapFrame)` pairs with frame times already on the
runtime's clock, and a descriptor to wait on. `UdpMocapSource` binds a UDP port and decodes the
emulator's MAVLink ATT_POS_MOCAP datagrams (groundstation.mocap.mavlink); `TrackerSource`
(groundstation.mocap.libmotioncapture) reads Vicon, OptiTrack, Qualisys and VRPN through
libmotioncapture behind the same interface (`open_mocap` picks one by the URL's scheme).
Capture times stay the tracker's (regular, jitter-free spacing for the
velocity filter), shifted onto the local clock by the lower envelope of (receive − capture)
(`ClockMapper`), which also notices a tracker (or emulator) restarted with its clock at zero.
"""

from __future__ import annotations

import socket
from collections.abc import Mapping
from typing import Protocol
from urllib.parse import urlparse

from groundstation.mocap.clock import ClockMapper
from groundstation.mocap.errors import MocapError
from groundstation.mocap.frame import MocapFrame
from groundstation.mocap.libmotioncapture import SCHEMES as TRACKER_SCHEMES
from groundstation.mocap.libmotioncapture import TrackerSource
from groundstation.mocap.mavlink import MocapDecoder


class MocapSource(Protocol):
    def fileno(self) -> int | None: ...

    def poll(self, now: float) -> list[tuple[str, MocapFrame]]:
        """Every frame that arrived since the last call, oldest first (never blocks)."""
        ...

    def close(self) -> None: ...


def parse_udp_url(url: str) -> tuple[str, int]:
    """("127.0.0.1", 14560) from "udp://127.0.0.1:14560" (host defaults to 127.0.0.1)."""
    u = urlparse(url)
    if u.scheme != "udp" or u.port is None:
        raise MocapError(f"motion capture URL must look like udp://HOST:PORT, got {url!r}")
    return u.hostname or "127.0.0.1", u.port


class UdpMocapSource:
    """ATT_POS_MOCAP over UDP; the MAVLink system id names the body (`ids`: id → vehicle)."""

    def __init__(self, url: str, ids: Mapping[int, str]) -> None:
        self.url = url
        self.ids = dict(ids)
        host, port = parse_udp_url(url)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.sock.bind((host, port))
        except OSError as e:
            self.sock.close()
            raise MocapError(f"cannot listen for motion capture on {url}: {e}") from None
        self.sock.setblocking(False)
        self.decoder = MocapDecoder()
        self.clocks: dict[str, ClockMapper] = {}
        self.unknown_ids: set[int] = set()
        self.frames = 0
        self.clock_resets = 0

    def fileno(self) -> int | None:
        return self.sock.fileno()

    def poll(self, now: float) -> list[tuple[str, MocapFrame]]:
        out: list[tuple[str, MocapFrame]] = []
        while True:
            try:
                data = self.sock.recv(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            for sysid, f in self.decoder.feed(data):
                name = self.ids.get(sysid)
                if name is None:
                    self.unknown_ids.add(sysid)
                    continue
                clock = self.clocks.setdefault(name, ClockMapper(window_s=5.0))
                if clock.observe(now, f.t):
                    self.clock_resets += 1
                local = clock.to_local(f.t)
                out.append((name, MocapFrame(local, f.position, f.yaw, f.valid)))
                self.frames += 1
        return out

    def close(self) -> None:
        self.sock.close()


def open_mocap(
    url: str | None, ids: Mapping[int, str], bodies: Mapping[str, str] | None = None
) -> MocapSource | None:
    """The source for `url` (None: no motion capture): `udp://HOST:PORT` (ATT_POS_MOCAP, `ids`:
    MAVLink system id → vehicle), or a tracker through libmotioncapture (`vicon://HOST`,
    `optitrack://HOST`, `qualisys://HOST`, `vrpn://HOST`, `mock://`; `bodies`: rigid body name
    → vehicle, default each vehicle's own name)."""
    if url is None:
        return None
    if url.startswith("udp://"):
        return UdpMocapSource(url, ids)
    scheme = urlparse(url).scheme
    if scheme in TRACKER_SCHEMES:
        return TrackerSource(url, bodies or {n: n for n in ids.values()})
    raise MocapError(
        f"unknown motion capture source {url!r}; supported: udp://HOST:PORT, "
        + ", ".join(f"{s}://HOST" for s in TRACKER_SCHEMES if s != "mock")
        + ", mock://"
    )
