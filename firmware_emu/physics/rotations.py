"""Rotation helpers: Z-Y-X Euler angles (thesis 2.1), yaw rotation, cross-product matrix."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def rot_z(yaw_rad: float) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body→inertial rotation of Z-Y-X Euler angles (thesis 2.1)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def euler_zyx(R: npt.ArrayLike) -> tuple[float, float, float]:
    """Z-Y-X Euler angles (φ, θ, ψ) of a rotation matrix, θ in [−π/2, π/2] [rad]."""
    m = np.asarray(R, dtype=float)
    theta = -math.asin(max(-1.0, min(1.0, float(m[2, 0]))))
    return (
        math.atan2(float(m[2, 1]), float(m[2, 2])),
        theta,
        math.atan2(float(m[1, 0]), float(m[0, 0])),
    )


def skew(v: npt.ArrayLike) -> np.ndarray:
    """[v×] of thesis 2.10."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vec3(a: npt.ArrayLike) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in np.asarray(a, dtype=float))
    return (x, y, z)
