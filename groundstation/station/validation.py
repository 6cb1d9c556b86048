"""Operator set-point validation, pure: finite numbers, inside the geofence, altitude ≥ 0.

A refused set point changes nothing (the runtime sends nothing new) and the error says which
number is wrong and what range it must lie in. The geofence is an axis-aligned box in the
inertial frame (z up), configurable per run (`StationSettings.geofence`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.station.errors import ValidationError


@dataclass(frozen=True)
class Geofence:
    """The box a set point must lie in [m]. Default: a 6 m × 6 m room, 2.5 m high."""

    x: tuple[float, float] = (-3.0, 3.0)
    y: tuple[float, float] = (-3.0, 3.0)
    z: tuple[float, float] = (0.0, 2.5)

    def __post_init__(self) -> None:
        for axis in ("x", "y", "z"):
            lo, hi = getattr(self, axis)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"geofence {axis} range must be finite with lo < hi, got {lo, hi}")
        if self.z[0] < 0.0:
            raise ValueError(f"geofence z must start at or above the ground, got {self.z[0]}")

    @classmethod
    def parse(cls, text: str) -> Geofence:
        """From "xmin,xmax,ymin,ymax,zmin,zmax" [m] (the CLI's --geofence)."""
        try:
            v = [float(s) for s in text.split(",")]
        except ValueError:
            raise ValueError(f"geofence must be six numbers, got {text!r}") from None
        if len(v) != 6:
            raise ValueError(
                f"geofence needs six numbers xmin,xmax,ymin,ymax,zmin,zmax, got {text!r}"
            )
        return cls((v[0], v[1]), (v[2], v[3]), (v[4], v[5]))

    def clamp(self, position: Sequence[float], margin_m: float = 0.0) -> tuple[float, float, float]:
        """``position`` moved into the box shrunk by ``margin_m`` on every side [m]."""
        x, y, z = (
            min(max(float(p), lo + margin_m), hi - margin_m)
            for p, (lo, hi) in zip(position, (self.x, self.y, self.z), strict=True)
        )
        return (x, y, z)

    def describe(self) -> str:
        return (
            f"x {self.x[0]:g}…{self.x[1]:g} m, y {self.y[0]:g}…{self.y[1]:g} m, "
            f"z {self.z[0]:g}…{self.z[1]:g} m"
        )


def validate_target(
    position: Sequence[float], yaw: float, fence: Geofence
) -> tuple[tuple[float, float, float], float]:
    """The set point as floats if it may be flown; ValidationError saying why not."""
    try:
        vals = [float(v) for v in position]
        yaw_f = float(yaw)
    except (TypeError, ValueError):
        raise ValidationError(f"set point must be numbers, got {position!r}, yaw {yaw!r}") from None
    if len(vals) != 3:
        raise ValidationError(f"set point needs x, y, z, got {len(vals)} numbers")
    for name, v in zip("xyz", vals, strict=True):
        if not math.isfinite(v):
            raise ValidationError(f"{name} = {v} is not a finite number")
    if not math.isfinite(yaw_f):
        raise ValidationError(f"yaw = {yaw_f} is not a finite number")
    x, y, z = vals
    if z < 0.0:
        raise ValidationError(f"z = {z:.2f} m is below the ground: altitude must be >= 0 m")
    for name, v, (lo, hi) in (("x", x, fence.x), ("y", y, fence.y), ("z", z, fence.z)):
        if not lo <= v <= hi:
            raise ValidationError(
                f"{name} = {v:.2f} m is outside the geofence ({name} {lo:g}…{hi:g} m)"
            )
    return (x, y, z), yaw_f
