"""Output limits of the high-level controller, with saturation flags.

Roll and pitch are limited per axis by user constraints (the thesis's wire format carries
±20°, THESIS-NOTES §4, §5); collective thrust is limited to [thrust_min_n, thrust_max_n].
The flags say which outputs were clipped so scenarios can report saturation time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from groundstation.control.errors import ControlError
from groundstation.control.inversion import AttitudeThrust

WIRE_TILT_LIMIT_RAD = math.radians(20.0)  # roll/pitch range of the thesis packet (int8 deg)


@dataclass(frozen=True)
class Limits:
    """User constraints on the high-level outputs."""

    max_roll_rad: float = WIRE_TILT_LIMIT_RAD  # |φ_des| limit [rad]
    max_pitch_rad: float = WIRE_TILT_LIMIT_RAD  # |θ_des| limit [rad]
    thrust_min_n: float = 0.0  # lowest collective thrust commanded [N]
    thrust_max_n: float = math.inf  # highest collective thrust commanded [N]; the thrust map
    #                                 caps it further at its full-throttle thrust

    def __post_init__(self) -> None:
        for name in ("max_roll_rad", "max_pitch_rad"):
            v = getattr(self, name)
            if not (0.0 < v <= math.pi / 2):
                raise ControlError(f"{name} must be in (0, π/2] rad, got {v}")
        if not (0.0 <= self.thrust_min_n < self.thrust_max_n):
            raise ControlError(
                "need 0 <= thrust_min_n < thrust_max_n, got "
                f"{self.thrust_min_n}, {self.thrust_max_n}"
            )

    @classmethod
    def from_degrees(
        cls,
        max_roll_deg: float = 20.0,
        max_pitch_deg: float = 20.0,
        thrust_min_n: float = 0.0,
        thrust_max_n: float = math.inf,
    ) -> Limits:
        """Build from operator-facing degrees (the UI unit)."""
        return cls(
            math.radians(max_roll_deg), math.radians(max_pitch_deg), thrust_min_n, thrust_max_n
        )


@dataclass(frozen=True)
class Saturation:
    """Which outputs the limits clipped on this tick."""

    roll: bool = False
    pitch: bool = False
    thrust_low: bool = False
    thrust_high: bool = False

    @property
    def any(self) -> bool:
        return self.roll or self.pitch or self.thrust_low or self.thrust_high

    @property
    def thrust(self) -> bool:
        return self.thrust_low or self.thrust_high


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def apply_limits(
    cmd: AttitudeThrust, limits: Limits, thrust_max_n: float | None = None
) -> tuple[AttitudeThrust, Saturation]:
    """Clip roll, pitch and thrust; return the limited command and the flags.

    `thrust_max_n`, if given, further lowers the upper thrust bound (e.g. the thrust map's
    full-throttle thrust); hitting either bound sets `thrust_high`.
    """
    t_hi = limits.thrust_max_n if thrust_max_n is None else min(limits.thrust_max_n, thrust_max_n)
    t_lo = min(limits.thrust_min_n, t_hi)
    roll = _clip(cmd.roll, -limits.max_roll_rad, limits.max_roll_rad)
    pitch = _clip(cmd.pitch, -limits.max_pitch_rad, limits.max_pitch_rad)
    thrust = _clip(cmd.thrust_n, t_lo, t_hi)
    sat = Saturation(
        roll=roll != cmd.roll,
        pitch=pitch != cmd.pitch,
        thrust_low=cmd.thrust_n < t_lo,
        thrust_high=cmd.thrust_n > t_hi,
    )
    return AttitudeThrust(roll=roll, pitch=pitch, thrust_n=thrust), sat
