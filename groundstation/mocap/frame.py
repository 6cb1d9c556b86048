"""groundstation.mocap.frame."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MocapFrame:
    """One motion-capture sample of one rigid body (inertial frame, z up)."""

    t: float  # capture time [s]
    position: tuple[float, float, float]  # [m]
    yaw: float  # body yaw ψ [rad]
    valid: bool = True  # False when the tracker lost the body
