"""The XBee serial radio link, one direction at a time (baud pacing, packetisation, latency, loss,
bit errors, outages), its presets and the link a lockstep run uses (`LinkSetup`). Pure.
Errors: `LinkError`.
"""

from firmware_emu.link.errors import LinkError
from firmware_emu.link.model import LinkModel, random_outage_windows
from firmware_emu.link.params import PRESETS, LinkParams, broadcast, node_to_node, perfect
from firmware_emu.link.setup import LinkSetup

__all__ = [
    "PRESETS",
    "LinkError",
    "LinkModel",
    "LinkParams",
    "LinkSetup",
    "broadcast",
    "node_to_node",
    "perfect",
    "random_outage_windows",
]
