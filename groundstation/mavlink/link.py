"""The MAVLink bridge's shell: the pymavlink connection (`udpout:`, `udpin:`, `tcpin:` …).

`MavlinkLink` owns the connection (`pymavlink.mavutil.mavlink_connection`, non-blocking: the
runtime's loop selects on `fileno()` and polls it with its other input), a MAVLink 2 parser for
what clients send, and one encoder per vehicle (each vehicle is its own MAVLink system, so each
has its own sequence numbers). It decides nothing: `MavlinkBridge` does.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from groundstation.mavlink.bridge import COMPONENT_ID, Outgoing
from groundstation.mavlink.errors import MavlinkError

PREFIXES = ("udpout:", "udpin:", "udp:", "udpbcast:", "tcpin:", "tcp:")
MAX_READS = 64  # reads per poll, so that a flood cannot hold the loop


def check_url(url: str) -> str:
    """`url` if pymavlink's connection syntax for a network link; MavlinkError otherwise."""
    if not url.startswith(PREFIXES) or url.count(":") < 2:
        raise MavlinkError(
            f"--mavlink must look like udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT "
            f"(pymavlink's connection syntax), got {url!r}"
        )
    return url


class MavlinkLink:
    """One MAVLink connection to ground control stations, carrying every vehicle's system."""

    def __init__(self, url: str, sysids: Iterable[int]) -> None:
        self.url = check_url(url)
        try:
            self.conn: Any = mavutil.mavlink_connection(
                url, source_system=1, source_component=COMPONENT_ID, dialect="common"
            )
        except OSError as e:
            raise MavlinkError(f"cannot open MAVLink link {url}: {e}") from None
        self.parser = mav.MAVLink(None, srcSystem=255, srcComponent=0)
        self.parser.robust_parsing = True
        self.encoders = {i: mav.MAVLink(None, srcSystem=i, srcComponent=COMPONENT_ID)
                         for i in sysids}  # fmt: skip
        self.rx_msgs = 0
        self.tx_msgs = 0
        self.bad = 0
        self.write_errors = 0

    def fileno(self) -> int | None:
        """What to select on (tcpin: the listening socket until a client connects)."""
        fd = getattr(self.conn, "fd", None)
        return fd if isinstance(fd, int) and fd >= 0 else None

    def poll(self) -> list[Any]:
        """Every message that arrived since the last call, oldest first (never blocks)."""
        out: list[Any] = []
        for _ in range(MAX_READS):
            try:
                data = self.conn.recv()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.bad += 1
                break
            if not data:
                break
            try:
                msgs = self.parser.parse_buffer(bytes(data)) or []
            except mav.MAVError:
                self.bad += 1
                continue
            for m in msgs:
                if m.get_type() == "BAD_DATA":
                    self.bad += 1
                    continue
                out.append(m)
        self.rx_msgs += len(out)
        return out

    def send(self, messages: Iterable[Outgoing]) -> None:
        """Pack each message as its vehicle's system and write it (errors are counted: a GCS
        that is not there yet must not stop the loop)."""
        for sysid, msg in messages:
            enc = self.encoders.get(sysid)
            if enc is None:
                continue
            data = bytes(msg.pack(enc))
            try:
                self.conn.write(data)  # one message a datagram, as autopilots send them
            except OSError:
                self.write_errors += 1
                continue
            self.tx_msgs += 1

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.conn.close()
