"""Body ↔ IMU frame for Euler angles (THESIS-NOTES §4, eq. 4.5).

The APM's IMU frame flips pitch and yaw relative to the body frame (FLU, z up):
`[φ, θ, ψ]_IMU = diag(1, −1, −1) [φ, θ, ψ]_body`. The map is its own inverse.
"""

from __future__ import annotations

import math

Euler = tuple[float, float, float]  # (roll, pitch, yaw) [rad]


def body_to_imu(roll: float, pitch: float, yaw: float) -> Euler:
    """Body-frame Euler angles [rad] → IMU-frame Euler angles [rad]."""
    return (roll, -pitch, -yaw)


def imu_to_body(roll: float, pitch: float, yaw: float) -> Euler:
    """IMU-frame Euler angles [rad] → body-frame Euler angles [rad]."""
    return (roll, -pitch, -yaw)


def yaw_body_to_imu(yaw: float) -> float:
    """Body yaw [rad] → IMU yaw [rad] (sign flip)."""
    return -yaw


def wrap_angle(angle: float) -> float:
    """Wrap an angle [rad] to [−π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
