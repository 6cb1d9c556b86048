"""The MAVLink bridge: each vehicle as a MAVLink system to ground control stations, closed by
default.

`groundstation --mavlink URL` (pymavlink's connection syntax: `udpout:127.0.0.1:14550`,
`udpin:127.0.0.1:14550`, `tcpin:127.0.0.1:5760`) lets QGroundControl, MAVProxy or Mission
Planner see and command the vehicles. Closed by default: a URL reaching beyond this machine
(`udpin:0.0.0.0:…`, a LAN host) is refused unless `--mavlink-remote` is given (exposure.py), and
`--mavlink-key FILE` (groundstation.keys) requires MAVLink 2 signing of every message, refusing
unsigned, forged and replayed ones (signing.py); every command is logged with its source address
and what became of it (audit.py).

`MavlinkBridge` (bridge.py) is the pure core, owning its parts: the signing policy, the command
translation (commands.py: the runtime's own requests, `groundstation.bus.VehicleAction`,
`SetTarget`, validated by `StationCore.handle` like the operator's), the periodic streams
(streams.py), the replies (replies.py) and the audit. `MavlinkLink` (link.py) is the thin shell
that owns the socket (transport.py) and signs what it sends; `MavlinkEndpoint` (endpoint.py)
joins them for the runtime (`groundstation.runtime.shell`), which polls it in its loop's input
handling. settings.py: `BridgeSettings` and `bridge_settings` (what the command line builds).
frames.py converts quadlink's world frame (z up) to local NED. Errors: `MavlinkError`.
"""

from groundstation.mavlink.bridge import MavlinkBridge
from groundstation.mavlink.endpoint import MavlinkEndpoint
from groundstation.mavlink.errors import MavlinkError
from groundstation.mavlink.exposure import check_exposure, check_url, parse_url
from groundstation.mavlink.frames import ned_to_world, world_to_ned
from groundstation.mavlink.link import MavlinkLink
from groundstation.mavlink.settings import BridgeSettings, bridge_settings
from groundstation.mavlink.signing import SigningPolicy, signing_stamp
from groundstation.mavlink.streams import CUSTOM_MODES

__all__ = [
    "CUSTOM_MODES",
    "BridgeSettings",
    "MavlinkBridge",
    "MavlinkEndpoint",
    "MavlinkError",
    "MavlinkLink",
    "SigningPolicy",
    "bridge_settings",
    "check_exposure",
    "check_url",
    "ned_to_world",
    "parse_url",
    "signing_stamp",
    "world_to_ned",
]
