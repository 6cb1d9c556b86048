"""The bridge's shell: the socket (`transport`), a MAVLink 2 parser per client and one
encoder per vehicle (each vehicle is its own MAVLink system, with its own sequence numbers and
signing stream).

`MavlinkLink.poll()` returns every message received with its source address ("udp HOST:PORT");
the messages keep their raw frame (`get_msgbuf()`) for the signing check, which is the bridge's
(`groundstation.mavlink.signing`): the parsers verify nothing. With a key, `send` signs what it
packs (pymavlink's signing, the timestamp kept at least the wall clock's, as MAVProxy does). It
decides nothing: `MavlinkBridge` does.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Any

from pymavlink.dialects.v20 import common as mav

from groundstation.keys import Secret
from groundstation.mavlink.exposure import check_url
from groundstation.mavlink.replies import Outgoing
from groundstation.mavlink.signing import signing_stamp
from groundstation.mavlink.transport import open_transport

COMPONENT_ID = mav.MAV_COMP_ID_AUTOPILOT1
MAX_PARSERS = 16  # clients with a parser of their own; the oldest is dropped beyond

Received = tuple[Any, str]  # (a pymavlink message, its source address)


class MavlinkLink:
    """One MAVLink connection to ground control stations, carrying every vehicle's system."""

    def __init__(
        self, url: str, sysids: Iterable[int], key: Secret | None = None, link_id: int = 1
    ) -> None:
        self.url = check_url(url)
        self.transport = open_transport(url, gated=key is not None)
        self.parsers: dict[str, Any] = {}
        self.encoders = {i: mav.MAVLink(None, srcSystem=i, srcComponent=COMPONENT_ID)
                         for i in sysids}  # fmt: skip
        self.signed = key is not None
        if key is not None:
            for enc in self.encoders.values():
                enc.signing.secret_key = key.reveal()
                enc.signing.sign_outgoing = True
                enc.signing.link_id = link_id
        self.rx_msgs = 0
        self.tx_msgs = 0
        self.bad = 0

    @property
    def write_errors(self) -> int:
        return self.transport.write_errors

    def fileno(self) -> int | None:
        """What to select on (tcpin: the listening socket until a client connects)."""
        return self.transport.fileno()

    def _parser(self, source: str) -> Any:
        p = self.parsers.pop(source, None)
        if p is None:
            p = mav.MAVLink(None, srcSystem=255, srcComponent=0)
            p.robust_parsing = True
            if len(self.parsers) >= MAX_PARSERS:
                del self.parsers[next(iter(self.parsers))]
        self.parsers[source] = p  # the newest last
        return p

    def poll(self) -> list[Received]:
        """Every message that arrived since the last call with its source, oldest first
        (never blocks)."""
        out: list[Received] = []
        try:
            chunks = self.transport.recv()
        except OSError:
            self.bad += 1
            return out
        for data, source in chunks:
            try:
                msgs = self._parser(source).parse_buffer(data) or []
            except mav.MAVError:
                self.bad += 1
                continue
            for m in msgs:
                if m.get_type() == "BAD_DATA":
                    self.bad += 1
                    continue
                out.append((m, source))
        self.rx_msgs += len(out)
        return out

    def send(self, messages: Iterable[Outgoing], unix_s: float | None = None) -> None:
        """Pack each message as its vehicle's system (signed with a key) and write it, one
        message a datagram as autopilots send them (errors are counted: a GCS that is not
        there yet must not stop the loop)."""
        stamp = signing_stamp(time.time() if unix_s is None else unix_s) if self.signed else 0
        for sysid, msg in messages:
            enc = self.encoders.get(sysid)
            if enc is None:
                continue
            if self.signed:
                enc.signing.timestamp = max(enc.signing.timestamp, stamp)
            errors = self.transport.write_errors
            self.transport.send(bytes(msg.pack(enc)))
            if self.transport.write_errors == errors:
                self.tx_msgs += 1

    def admit(self, source: str) -> None:
        """`source` passed the bridge's checks: it may hear the vehicles (udpin with signing)."""
        self.transport.admit(source)

    def close(self) -> None:
        self.transport.close()
