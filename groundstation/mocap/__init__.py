"""Motion capture: `MocapFrame` and the sources behind one interface (`MocapSource`): UDP/MAVLink
ATT_POS_MOCAP (`UdpMocapSource`) and trackers through libmotioncapture (`TrackerSource`: Vicon,
OptiTrack, Qualisys, VRPN, mock; `to_world` is its frame and unit conversion).

`ClockMapper` maps a remote sender's clock onto ours (also used for the vehicles' telemetry).
"""

from groundstation.mocap.clock import ClockMapper
from groundstation.mocap.errors import MocapError
from groundstation.mocap.frame import MocapFrame
from groundstation.mocap.libmotioncapture import TrackerSource, to_world
from groundstation.mocap.mavlink import MocapDecoder, MocapEncoder
from groundstation.mocap.udp import MocapSource, UdpMocapSource, open_mocap

__all__ = [
    "ClockMapper",
    "MocapDecoder",
    "MocapEncoder",
    "MocapError",
    "MocapFrame",
    "MocapSource",
    "TrackerSource",
    "UdpMocapSource",
    "open_mocap",
    "to_world",
]
