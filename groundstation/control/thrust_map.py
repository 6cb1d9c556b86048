"""Collective thrust [N] ↔ ESC pulse width [µs] (THESIS-NOTES §4, eq. 4.4).

Model: the ESC makes rotor speed roughly linear in throttle above the idle pulse, and rotor
thrust is `k_T ω²` (3.1), so thrust grows with the square of the throttle fraction:

    u = (pulse − pulse_min) / (pulse_max − pulse_min) ∈ [0, 1]
    T = T_full u²        ⇔        pulse = pulse_min + (pulse_max − pulse_min) √(T / T_full)

`T_full` is the total thrust at `pulse_max`. The thesis tuned its map "so that unit z-gains
hover"; `ThrustMap.tuned_for_hover` reproduces that: it picks `T_full` so that the hover thrust
m g maps exactly to a measured hover pulse. Both directions clip to the map's range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from groundstation.control.errors import ControlError
from groundstation.control.inversion import G_STANDARD


@dataclass(frozen=True, kw_only=True)
class ThrustMap:
    """Square-root throttle curve between the ESC's idle and full pulses."""

    pulse_min_us: float = 1100.0  # ESC pulse giving zero (idle) thrust [µs]
    pulse_max_us: float = 2000.0  # ESC pulse giving full thrust [µs]
    thrust_full_n: float  # total collective thrust at pulse_max_us [N]

    def __post_init__(self) -> None:
        if not (0.0 < self.pulse_min_us < self.pulse_max_us < math.inf):
            raise ControlError(
                f"need 0 < pulse_min_us < pulse_max_us, got {self.pulse_min_us}, "
                f"{self.pulse_max_us}"
            )
        if not (0.0 < self.thrust_full_n < math.inf):
            raise ControlError(f"thrust_full_n must be finite and > 0, got {self.thrust_full_n}")

    @classmethod
    def tuned_for_hover(
        cls,
        mass_kg: float,
        hover_pulse_us: float,
        g: float = G_STANDARD,
        pulse_min_us: float = 1100.0,
        pulse_max_us: float = 2000.0,
    ) -> ThrustMap:
        """Map whose hover thrust `mass_kg · g` [N] gives exactly `hover_pulse_us` [µs]."""
        if not (pulse_min_us < hover_pulse_us < pulse_max_us):
            raise ControlError(
                f"hover_pulse_us must lie strictly inside ({pulse_min_us}, {pulse_max_us}), "
                f"got {hover_pulse_us}"
            )
        if not (0.0 < mass_kg < math.inf and 0.0 < g < math.inf):
            raise ControlError(f"mass_kg and g must be finite and > 0, got {mass_kg}, {g}")
        u_hover = (hover_pulse_us - pulse_min_us) / (pulse_max_us - pulse_min_us)
        return cls(
            pulse_min_us=pulse_min_us,
            pulse_max_us=pulse_max_us,
            thrust_full_n=mass_kg * g / (u_hover * u_hover),
        )

    def pulse_from_thrust(self, thrust_n: float) -> float:
        """ESC pulse [µs] for a total thrust [N], clipped to [pulse_min_us, pulse_max_us]."""
        if math.isnan(thrust_n):
            raise ControlError("thrust_n is NaN")
        u = math.sqrt(min(max(thrust_n, 0.0), self.thrust_full_n) / self.thrust_full_n)
        return self.pulse_min_us + (self.pulse_max_us - self.pulse_min_us) * u

    def thrust_from_pulse(self, pulse_us: float) -> float:
        """Total thrust [N] for an ESC pulse [µs], the pulse clipped to the map's range."""
        if math.isnan(pulse_us):
            raise ControlError("pulse_us is NaN")
        p = min(max(pulse_us, self.pulse_min_us), self.pulse_max_us)
        u = (p - self.pulse_min_us) / (self.pulse_max_us - self.pulse_min_us)
        return self.thrust_full_n * u * u
