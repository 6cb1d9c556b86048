"""A coupled stack's own wake: `wake_thrust_factors` for rotors that keep their places.

The rotors of a coupled stack never move relative to each other (in its body frame), so what
depends on the geometry only is worked out once, and each LL period's call with new thrusts
does the rest (`firmware_emu.coupling.wake` is the model; this is the same arithmetic, split).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from firmware_emu.coupling.aero import RHO_LAB, induced_velocity_hover
from firmware_emu.coupling.errors import AeroError
from firmware_emu.coupling.wake import (
    HORC_PROP,
    WAKE_MIXING_ONSET_M,
    WAKE_SPREAD_RATE,
    Propeller,
    disk_overlap_fraction,
    fixed_speed_thrust_ratio,
    slipstream_at,
)


class StackWake:
    """`wake_thrust_factors` for hubs that keep their places relative to each other (the rotors
    of a coupled stack, in its body frame), for repeated calls with new thrusts.

    What depends on the geometry only is computed once per (lower, upper) rotor pair: the
    slipstream's growth, its top-hat radius and the disk overlap (the radius does not depend on
    the thrust). Each call then does `wake_thrust_factors`'s remaining operations, in its order,
    on the same values: the same factors to the bit (pinned by a test). An upper rotor whose
    hover induced velocity is 0 (its slipstream is no jet at all) takes the general path.
    """

    def __init__(
        self,
        upper_rotors_m: Sequence[Sequence[float]],
        lower_rotors_m: Sequence[Sequence[float]],
        k_thrust: float,
        prop: Propeller = HORC_PROP,
        rho: float = RHO_LAB,
        mixing_rate: float = WAKE_SPREAD_RATE,
        mixing_onset_m: float = WAKE_MIXING_ONSET_M,
    ) -> None:
        R = prop.radius_m
        if R <= 0.0:
            raise AeroError("rotor radius must be positive")
        self.n_upper, self.n_lower = len(upper_rotors_m), len(lower_rotors_m)
        self._k_thrust, self._prop, self._rho = k_thrust, prop, rho
        self._mixing = (mixing_rate, mixing_onset_m)
        self._area_u = math.pi * R**2  # as wake_thrust_factors writes each area
        self._area = prop.area_m2
        # per lower rotor, per upper rotor: (h, lateral, growth, r, r_w, mixes, overlap);
        # where the jet does not mix (h ≤ 0 or no mixing) its radius is r and its speed v
        self._geometry: list[list[tuple[float, float, float, float, float, bool, float]]] = []
        for pl in lower_rotors_m:
            row = []
            for pu in upper_rotors_m:
                h = pu[2] - pl[2]
                lateral = math.hypot(pu[0] - pl[0], pu[1] - pl[1])
                growth = 1.0 + h / math.hypot(h, R)
                r, r_w, mixes = math.nan, math.nan, False
                if growth <= 1e-12:  # far above the disk: no inflow, an infinite tube
                    radius = math.inf
                else:
                    r = R / math.sqrt(growth)
                    mixes = h > 0.0 and mixing_rate > 0.0
                    if mixes:
                        r_w = r + mixing_rate * h * h / (h + mixing_onset_m)
                    radius = r_w if mixes else r
                f = disk_overlap_fraction(R, radius, lateral)
                row.append((h, lateral, growth, r, r_w, mixes, f))
            self._geometry.append(row)

    def factors(
        self, upper_thrusts_n: Sequence[float], lower_clean_thrusts_n: Sequence[float]
    ) -> tuple[float, ...]:
        """Per-rotor thrust factors of the lower rotors (see `wake_thrust_factors`)."""
        if len(upper_thrusts_n) != self.n_upper:
            raise AeroError("one thrust per upper rotor")
        if len(lower_clean_thrusts_n) != self.n_lower:
            raise AeroError("one clean thrust per lower rotor")
        prop, rho, k_thrust = self._prop, self._rho, self._k_thrust
        R = prop.radius_m
        mixing_rate, mixing_onset_m = self._mixing
        uppers = [
            (j, induced_velocity_hover(tu, rho, self._area_u))
            for j, tu in enumerate(upper_thrusts_n)
            if tu > 0.0
        ]
        factors: list[float] = []
        for row, t0 in zip(self._geometry, lower_clean_thrusts_n, strict=True):
            if t0 <= 0.0:
                factors.append(1.0)
                continue
            omega = math.sqrt(t0 / k_thrust)
            v0 = induced_velocity_hover(t0, rho, self._area)
            vp = prop.pitch_speed(omega)
            cover, loss = 0.0, 0.0
            for j, v_h in uppers:
                h, lateral, growth, r, r_w, mixes, f = row[j]
                if v_h == 0.0:  # `slipstream_at`'s degenerate case: the general path
                    radius, speed = slipstream_at(v_h, R, h, mixing_rate, mixing_onset_m)
                    f = disk_overlap_fraction(R, radius, lateral)
                elif growth <= 1e-12:
                    speed = 0.0
                elif mixes:  # `slipstream_at`'s (r_w, v r / r_w), v = v_h growth
                    speed = v_h * growth * r / r_w
                else:
                    speed = v_h * growth
                if f > 0.0:
                    cover += f
                    loss += f * (1.0 - fixed_speed_thrust_ratio(speed, v0, vp))
            if cover > 1.0:
                loss /= cover
            factors.append(1.0 - loss)
        return tuple(factors)
