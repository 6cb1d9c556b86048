"""groundstation.runtime.settings."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from groundstation.mavlink.settings import BridgeSettings
from groundstation.station.validation import Geofence


@dataclass(frozen=True)
class RuntimeSettings:
    """The runtime's rates, timeouts and safety policy (all times in seconds)."""

    rate_hz: float = 20.0  # high-level loop (thesis: 10–20 Hz); up to 100 Hz
    snapshot_hz: float = 10.0  # state sent to the UI
    heartbeat_hz: float = 1.0  # v2 heartbeats to each vehicle
    link_stats_hz: float = 1.0  # /<vehicle>/link records in the log
    baud: int = 19200  # serial rate of every link [bit/s] (thesis §4.2.2)
    radio: str = "xbee"  # "xbee" (transparent mode, store-and-forward) or "wire"
    geofence: Geofence = field(default_factory=Geofence)
    command_retry_s: float = 0.3  # resend an unacknowledged command after this long
    command_tries: int = 4  # give up (and say so) after this many sends
    reconnect_s: float = 0.5  # between attempts to reopen a lost port
    mocap_timeout_s: float = 0.3  # older motion capture: stop sending set points in flight
    link_timeout_s: float = 0.3  # no good frame for this long on an open port: link lost
    disarm_on_landed: bool = True  # send DISARM when a landing completes
    airborne_m: float = 0.15  # above this height a vehicle counts as flying (idle refused)
    reach_tolerance_m: float = 0.15  # "reached" in flight scripts and the UI
    # Scheduling of the runtime process: "fifo" tries SCHED_FIFO (needs root or CAP_SYS_NICE /
    # an rtprio limit), falling back to nice -10, then to normal; "nice" skips FIFO; "normal"
    # changes nothing. What was obtained is logged and shown.
    scheduling: str = "fifo"
    # the MAVLink bridge (--mavlink): rates, loopback-only unless allowed, the signing key
    mavlink: BridgeSettings = field(default_factory=BridgeSettings)

    def __post_init__(self) -> None:
        if not (1.0 <= self.rate_hz <= 200.0):
            raise ValueError(f"rate_hz must be in [1, 200] Hz, got {self.rate_hz}")
        if self.scheduling not in ("fifo", "nice", "normal"):
            raise ValueError(f"scheduling must be fifo, nice or normal, got {self.scheduling!r}")
        if self.radio not in ("xbee", "wire"):
            raise ValueError(f"radio must be 'xbee' or 'wire', got {self.radio!r}")
        for name in ("snapshot_hz", "heartbeat_hz", "link_stats_hz"):
            if not (0.0 < getattr(self, name) < math.inf):
                raise ValueError(f"{name} must be > 0")

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz
