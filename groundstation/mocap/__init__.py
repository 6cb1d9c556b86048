"""Motion capture: `MocapFrame` and the sources behind one interface (UDP/MAVLink ATT_POS_MOCAP).

`ClockMapper` maps a remote sender's clock onto ours (also used for the vehicles' telemetry).
"""

from groundstation.mocap.clock import ClockMapper
from groundstation.mocap.errors import MocapError
from groundstation.mocap.frame import MocapFrame
from groundstation.mocap.mavlink import MocapDecoder, MocapEncoder
from groundstation.mocap.udp import UdpMocapSource, open_mocap

__all__ = [
    "ClockMapper",
    "MocapDecoder",
    "MocapEncoder",
    "MocapError",
    "MocapFrame",
    "UdpMocapSource",
    "open_mocap",
]
