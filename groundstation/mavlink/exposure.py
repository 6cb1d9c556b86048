"""Who can reach the bridge: its URL parsed, and the rule that it stays on this machine unless
the operator says otherwise. Pure.

    udpin:HOST:PORT  (udp:)   listen on HOST; answer every client heard
    udpout:HOST:PORT          send to HOST; hear only HOST (a connected socket)
    tcpin:HOST:PORT           listen on HOST; one client at a time
    tcp:HOST:PORT             connect to HOST

HOST 127.0.0.1 / ::1 / localhost keeps the bridge on this machine (a udpout socket is bound to
loopback too, so nothing from the network reaches it). Any other host (0.0.0.0, a LAN address,
a name) is `remote`: `check_exposure` refuses it unless `allow_remote` (`--mavlink-remote`),
and warns when it is allowed without signing.
"""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass

from groundstation.mavlink.errors import MavlinkError

KINDS = {"udpin": "udpin", "udp": "udpin", "udpout": "udpout", "tcpin": "tcpin", "tcp": "tcp"}
LOOPBACK_NAMES = ("localhost",)


@dataclass(frozen=True)
class BridgeUrl:
    """A parsed `--mavlink` URL: kind (udpin, udpout, tcpin, tcp), host, port."""

    kind: str
    host: str
    port: int

    @property
    def loopback(self) -> bool:
        return is_loopback(self.host)

    @property
    def listens(self) -> bool:
        return self.kind in ("udpin", "tcpin")

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def is_loopback(host: str) -> bool:
    """Whether `host` is this machine only (127.0.0.0/8, ::1, localhost)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False  # a name: whatever it resolves to, it is not known to be loopback


def parse_url(url: str) -> BridgeUrl:
    """`url` parsed; MavlinkError saying what is expected otherwise."""
    scheme, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if scheme not in KINDS or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise MavlinkError(
            f"--mavlink must look like udpout:HOST:PORT, udpin:HOST:PORT, tcpin:HOST:PORT or "
            f"tcp:HOST:PORT (pymavlink's connection syntax), got {url!r}"
        )
    return BridgeUrl(KINDS[scheme], host.strip("[]"), int(port))


def check_url(url: str) -> str:
    """`url` if it parses (see `parse_url`); MavlinkError otherwise."""
    parse_url(url)
    return url


def check_exposure(url: str, *, allow_remote: bool, signed: bool) -> list[str]:
    """Warnings for the operator about who can reach the bridge at `url`; MavlinkError if it
    reaches beyond this machine and `allow_remote` is not given."""
    u = parse_url(url)
    if u.loopback:
        return []
    where = (f"listens on {u.host}" if u.listens else f"talks to {u.host}") + f":{u.port}"
    if not allow_remote:
        raise MavlinkError(
            f"--mavlink {url} {where}, beyond this machine: anything that can reach it could "
            f"command the vehicles. Use 127.0.0.1 (the default is loopback only), or give "
            f"--mavlink-remote to mean it (with --mavlink-key FILE to require signing)"
        )
    if not signed:
        return [
            f"MAVLink bridge {where} WITHOUT signing: anyone who can reach it can arm and fly "
            f"the vehicles (give --mavlink-key FILE to require MAVLink 2 signing)"
        ]
    return []
