"""The MAVLink bridge: each vehicle as a MAVLink system to ground control stations.

`groundstation --mavlink URL` (pymavlink's connection syntax: `udpout:127.0.0.1:14550`,
`udpin:0.0.0.0:14550`, `tcpin:0.0.0.0:5760`) lets QGroundControl, MAVProxy or Mission Planner
see and command the vehicles. `MavlinkBridge` (bridge.py) is the pure core: decoded MAVLink
messages and the runtime's snapshots, answers and events in; the runtime's own requests
(`groundstation.bus.VehicleAction`, `SetTarget`, validated by `StationCore.handle` like the
operator's) and MAVLink messages out. `MavlinkLink` (link.py) is the thin shell that owns the
connection; the runtime (`groundstation.runtime.shell`) polls it in its loop's input handling.
frames.py converts quadlink's world frame (z up) to local NED. Errors: `MavlinkError`.
"""

from groundstation.mavlink.bridge import CUSTOM_MODES, BridgeSettings, MavlinkBridge
from groundstation.mavlink.endpoint import MavlinkEndpoint
from groundstation.mavlink.errors import MavlinkError
from groundstation.mavlink.frames import ned_to_world, world_to_ned
from groundstation.mavlink.link import MavlinkLink, check_url

__all__ = [
    "CUSTOM_MODES",
    "BridgeSettings",
    "MavlinkBridge",
    "MavlinkEndpoint",
    "MavlinkError",
    "MavlinkLink",
    "check_url",
    "ned_to_world",
    "world_to_ned",
]
