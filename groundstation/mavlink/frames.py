"""quadlink's world frame ↔ MAVLink's local NED frame, pure.

quadlink's inertial frame (groundstation.station, firmware_emu.physics) is x forward (north),
y left, z up; MAVLink's LOCAL_NED is x north, y east, z down. So NED = diag(1, −1, −1)·ours,
for positions and velocities alike, and the map is its own inverse. Yaw (about z up in ours,
about z down in NED) flips sign. Attitude as the vehicle reports it (the APM's IMU frame:
`[φ, θ, ψ]_IMU = diag(1, −1, −1)[φ, θ, ψ]_body`, groundstation.control.frames) is already in
MAVLink's FRD/NED convention: ATTITUDE carries it unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Vec3 = tuple[float, float, float]


def world_to_ned(v: Sequence[float]) -> Vec3:
    """A position or velocity in quadlink's frame (z up) → local NED."""
    return (float(v[0]), -float(v[1]), -float(v[2]))


def ned_to_world(v: Sequence[float]) -> Vec3:
    """A position or velocity in local NED → quadlink's frame (z up)."""
    return (float(v[0]), -float(v[1]), -float(v[2]))


def yaw_world_to_ned(yaw: float) -> float:
    """Yaw about z up [rad] → heading about z down [rad], in [−π, π)."""
    return _wrap(-yaw)


def yaw_ned_to_world(yaw: float) -> float:
    """Heading about z down [rad] → yaw about z up [rad], in [−π, π)."""
    return _wrap(-yaw)


def frd_offset_to_ned(offset: Sequence[float], heading_ned: float) -> Vec3:
    """A body offset (forward, right, down) [m] → a NED offset, for a vehicle heading
    `heading_ned` [rad] (MAV_FRAME_BODY_FRD / BODY_OFFSET_NED)."""
    f, r, d = (float(x) for x in offset)
    c, s = math.cos(heading_ned), math.sin(heading_ned)
    return (f * c - r * s, f * s + r * c, d)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
