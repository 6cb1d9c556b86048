"""Quantisation between SI values and wire integers: round half up, then clamp or wrap.

C equivalent: ``(int32_t)floorf(x * scale + 0.5f)`` after the float has been clamped (clamped
fields) or reduced to [-π, π] with ``remainderf`` (wrapped angles).
"""

from __future__ import annotations

import math

from groundstation.protocol.errors import ProtocolError


def require_finite(x: float, what: str) -> float:
    """``x`` as float, or ProtocolError naming the field."""
    v = float(x)
    if not math.isfinite(v):
        raise ProtocolError(f"{what} is {v}; the wire needs a finite value (check its source)")
    return v


def clamped(x: float, scale: float, lo: int, hi: int, what: str) -> int:
    """``round(x · scale)`` clamped to [lo, hi] counts."""
    v = require_finite(x, what) * scale
    v = min(max(v, float(lo)), float(hi))
    return min(max(math.floor(v + 0.5), lo), hi)


def wrapped_angle(x_rad: float, counts_per_deg: int, what: str) -> int:
    """Angle [rad] as counts of 1/counts_per_deg degree, wrapped to [-180°, 180°)."""
    r = math.remainder(require_finite(x_rad, what), math.tau)  # exact, in [-π, π]
    half = 180 * counts_per_deg
    v = math.floor(math.degrees(r) * counts_per_deg + 0.5)
    return (v + half) % (2 * half) - half


def clamped_angle(x_rad: float, counts_per_deg: int, limit_deg: float, what: str) -> int:
    """Angle [rad] as counts of 1/counts_per_deg degree, clamped to ±limit_deg."""
    lim = round(limit_deg * counts_per_deg)
    return clamped(math.degrees(require_finite(x_rad, what)), counts_per_deg, -lim, lim, what)


def angle_from_counts(v: int, counts_per_deg: int) -> float:
    """Counts of 1/counts_per_deg degree → rad."""
    return math.radians(v / counts_per_deg)
