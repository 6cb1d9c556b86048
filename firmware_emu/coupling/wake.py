"""The upper vehicle's wake on a lower one: thrust factors of rotors in slipstreams.

Blade element momentum theory on the momentum-theory slipstream of `firmware_emu.coupling.aero`
(thesis 2.3.3; Leishman, *Principles of Helicopter Aerodynamics*, ch. 2–3). Pure functions;
SI units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from firmware_emu.coupling.aero import RHO_LAB, disk_area, induced_velocity_hover
from firmware_emu.coupling.errors import AeroError


@dataclass(frozen=True)
class Propeller:
    """Fixed-pitch propeller geometry [m].

    ``pitch_m`` is the geometric pitch (advance per revolution). For a helical, constant-pitch
    blade the section angle is θ(r) ≈ p/(2π r): an *ideally twisted* blade in Leishman's sense,
    whose blade-element thrust vanishes when the total inflow through the disk reaches the pitch
    speed ``v_p = p ω / (2π)``. Using the geometric pitch ignores camber (real props reach zero
    thrust at a somewhat higher inflow), so the loss predicted below is on the high side.
    """

    diameter_m: float
    pitch_m: float

    @property
    def radius_m(self) -> float:
        return 0.5 * self.diameter_m

    @property
    def area_m2(self) -> float:
        return disk_area(self.diameter_m)

    def pitch_speed(self, omega_rad_s: float) -> float:
        """Inflow at which the blade stops lifting, ``p ω/(2π)`` [m/s]."""
        return self.pitch_m * omega_rad_s / (2.0 * math.pi)


# Thesis table 4.1 lists "QAV 250 propellers": the 5 × 3 inch (5030) props that shipped with the
# QAV250 kit (pitch is an estimate; the thesis gives only the 0.127 m diameter). Cross-check: at
# the HORC hover speed (1142 rad/s) the pitch speed is 13.9 m/s, close to the 13.8 m/s a
# blade-element estimate (solidity 0.12, lift slope 5.7) gives for the same thrust.
HORC_PROP = Propeller(diameter_m=0.127, pitch_m=3.0 * 0.0254)

# Slipstream mixing (estimates). A free rotor slipstream eventually becomes a turbulent round
# jet; the top-hat radius of a round jet grows at ≈ 0.08 per unit length (half-velocity spreading
# rate 0.094, Pope 2000 §5.1, times 0.85 for the top-hat of equal momentum flux). The tip-vortex
# sheath keeps the near wake coherent for roughly a diameter, so spreading is phased in over
# ``WAKE_MIXING_ONSET_M``. Both only matter for how fast the loss fades far below; the thesis's
# picture (no mixing) is ``mixing_rate=0``.
WAKE_SPREAD_RATE = 0.08
WAKE_MIXING_ONSET_M = 0.127

# Merging of one vehicle's slipstreams (estimate). The top-hat jets above stay separate and
# sharp-edged however far below; really the four jets of a quadrotor touch once their radius
# reaches half the hub spacing (0.088 m for the HORC quad, at ≈ 0.6 m below by `slipstream`)
# and merge into one smooth column (Jain et al. 2019, "Modeling of aerodynamic disturbances for
# proximity flight of multirotors", ICUAS, observe a single jet a few diameters below). A merged
# column loads a lower vehicle's rotors alike, so `merge_wake_factors` blends the per-rotor
# factors into their mean: separate above ``WAKE_MERGE_START_M``, merged below
# ``WAKE_MERGE_END_M``. Without it a vehicle 1 m under another is torqued by the edges of jets
# that have in fact merged.
WAKE_MERGE_START_M = 0.3
WAKE_MERGE_END_M = 0.9


@dataclass(frozen=True)
class Slipstream:
    """Top-hat slipstream of one rotor at some distance below its disk."""

    radius_m: float
    speed_m_s: float  # axial velocity, downward (toward −z of the rotor)


def slipstream(
    thrust_n: float,
    rotor_radius_m: float,
    distance_below_m: float,
    rho: float = RHO_LAB,
    mixing_rate: float = WAKE_SPREAD_RATE,
    mixing_onset_m: float = WAKE_MIXING_ONSET_M,
) -> Slipstream:
    """Radius and speed of a hovering rotor's slipstream at ``distance_below_m`` (h) [m, m/s].

    Momentum part: the axial velocity on the axis of a uniformly loaded actuator disk (a
    semi-infinite vortex cylinder, Leishman §3 / Branlard & Gaunaa 2015) is
    ``v(h) = v_h (1 + h/sqrt(h² + R²))``: v_h at the disk, 2 v_h fully contracted (h ≫ R), and
    decaying upstream (h < 0, the capture tube above the rotor). Continuity gives the top-hat radius
    ``r(h) = R sqrt(v_h / v(h))`` (R/√2 far below, the thesis's "half the disk area").
    Mixing part (h > 0 only): ``r_w = r(h) + α h²/(h + L)`` with momentum flux conserved,
    ``v_w = v(h) r(h)/r_w``, so far below the jet widens linearly and slows as 1/h.
    """
    if rotor_radius_m <= 0.0:
        raise AeroError("rotor radius must be positive")
    v_h = induced_velocity_hover(thrust_n, rho, math.pi * rotor_radius_m**2)
    return Slipstream(
        *slipstream_at(v_h, rotor_radius_m, distance_below_m, mixing_rate, mixing_onset_m)
    )


def slipstream_at(
    v_h: float, rotor_radius_m: float, h: float, mixing_rate: float, mixing_onset_m: float
) -> tuple[float, float]:
    """`slipstream`'s (radius, speed) from the rotor's hover induced velocity ``v_h`` (which
    depends on the thrust only, so `wake_thrust_factors` computes it once per upper rotor)."""
    growth = 1.0 + h / math.hypot(h, rotor_radius_m)
    if v_h == 0.0 or growth <= 1e-12:
        return (math.inf if v_h else 0.0, 0.0)
    v = v_h * growth
    r = rotor_radius_m / math.sqrt(growth)
    if h > 0.0 and mixing_rate > 0.0:
        r_w = r + mixing_rate * h * h / (h + mixing_onset_m)
        return (r_w, v * r / r_w)
    return (r, v)


def disk_overlap_fraction(disk_radius_m: float, wake_radius_m: float, distance_m: float) -> float:
    """Fraction of a disk's area covered by a circular wake whose axis is ``distance_m`` away.

    Exact circle–circle intersection area over the disk area; 0 when laterally clear
    (d ≥ R + r), C¹ in d.
    """
    R, r, d = disk_radius_m, wake_radius_m, abs(distance_m)
    if r <= 0.0 or d >= R + r:
        return 0.0
    if d <= abs(R - r):
        return min(1.0, (r / R) ** 2)
    a1 = math.acos(max(-1.0, min(1.0, (d * d + R * R - r * r) / (2.0 * d * R))))
    a2 = math.acos(max(-1.0, min(1.0, (d * d + r * r - R * R) / (2.0 * d * r))))
    k = 0.5 * math.sqrt(max(0.0, (-d + R + r) * (d + R - r) * (d - R + r) * (d + R + r)))
    return (R * R * a1 + r * r * a2 - k) / (math.pi * R * R)


def fixed_speed_thrust_ratio(
    inflow_m_s: float, clean_induced_m_s: float, pitch_speed_m_s: float
) -> float:
    """Thrust per area with external inflow V, over the clean value, at the same rotor speed.

    Blade element momentum theory (Leishman §3.2) for an ideally twisted blade: on every annulus
    blade-element thrust per area is ``ρ K (v_p − v)`` and momentum gives ``2 ρ v (v − V)``, v being
    the total velocity through the disk and K = σ a Ω R/4 (independent of radius). K follows from
    the clean state (V = 0, v = v₀): ``K = 2 v₀²/(v_p − v₀)``. With inflow V:
    ``2 v² + (K − 2V) v − K v_p = 0`` and the ratio is ``(v_p − v)/(v_p − v₀)``.
    Since v₀ and v_p both scale with ω, the ratio depends on V/ω only. Clipped to [0, 1]: past the
    pitch speed a real prop windmills, which this model does not cover.
    """
    v0, vp, V = clean_induced_m_s, pitch_speed_m_s, inflow_m_s
    if v0 <= 0.0 or V <= 0.0:
        return 1.0
    if vp <= v0:
        raise AeroError("pitch speed must exceed the clean induced velocity (pitch too small)")
    K = 2.0 * v0 * v0 / (vp - v0)
    bq = K - 2.0 * V
    v = (-bq + math.sqrt(bq * bq + 8.0 * K * vp)) / 4.0
    return min(1.0, max(0.0, (vp - v) / (vp - v0)))


def wake_thrust_factors(
    upper_rotors_m: Sequence[Sequence[float]],
    upper_thrusts_n: Sequence[float],
    lower_rotors_m: Sequence[Sequence[float]],
    lower_clean_thrusts_n: Sequence[float],
    k_thrust: float,
    prop: Propeller = HORC_PROP,
    rho: float = RHO_LAB,
    mixing_rate: float = WAKE_SPREAD_RATE,
    mixing_onset_m: float = WAKE_MIXING_ONSET_M,
) -> tuple[float, ...]:
    """Per-rotor thrust factor (≤ 1) of the lower vehicle's rotors in the upper's slipstreams.

    Positions are rotor hubs in one frame whose z axis is the common thrust axis (the coupled
    body frame, or any frame when both vehicles are level); vertical separation ``h = z_u − z_l``,
    lateral offset ``hypot(Δx, Δy)``. For each lower rotor and each upper rotor j: the upper's
    slipstream at h (`slipstream`, from its current thrust) covers a fraction f_j of the lower
    disk with inflow V_j; on that part the thrust per area at fixed speed drops to
    τ_j = `fixed_speed_thrust_ratio` (BEMT, from the lower rotor's clean thrust k_T ω²). Then
    ``factor = 1 − Σ f_j (1 − τ_j)`` (Σ f_j capped at 1; overlapping wakes are not merged).

    Properties: 1 when laterally clear; → 1 far below (jet decays) and far above (capture tube
    slows); continuous in h and lateral offset. At h = 0 on axis the whole disk sees V = v_u,
    the climb case of momentum theory; fully contracted (no mixing, h ≫ R) half the disk sees
    2 v_u, the thesis's picture. Not modelled: wake skew in forward flight or tilt, swirl, the
    lower's reaction-torque change, ground effect, and the lower's capture tube speeding up the
    upper's inflow (call again with roles swapped if that matters; it is a few per cent).
    """
    if len(upper_rotors_m) != len(upper_thrusts_n):
        raise AeroError("one thrust per upper rotor")
    if len(lower_rotors_m) != len(lower_clean_thrusts_n):
        raise AeroError("one clean thrust per lower rotor")
    R = prop.radius_m
    A = prop.area_m2
    if R <= 0.0:
        raise AeroError("rotor radius must be positive")
    # Each upper rotor's (hub, v_h) once: its slipstream's strength depends on its thrust only.
    area_u = math.pi * R**2
    uppers = [
        (pu, induced_velocity_hover(tu, rho, area_u))
        for pu, tu in zip(upper_rotors_m, upper_thrusts_n, strict=True)
        if tu > 0.0
    ]
    factors: list[float] = []
    for pl, t0 in zip(lower_rotors_m, lower_clean_thrusts_n, strict=True):
        if t0 <= 0.0:
            factors.append(1.0)
            continue
        omega = math.sqrt(t0 / k_thrust)
        v0 = induced_velocity_hover(t0, rho, A)
        vp = prop.pitch_speed(omega)
        cover, loss = 0.0, 0.0
        for pu, v_h in uppers:
            radius, speed = slipstream_at(v_h, R, pu[2] - pl[2], mixing_rate, mixing_onset_m)
            f = disk_overlap_fraction(R, radius, math.hypot(pu[0] - pl[0], pu[1] - pl[1]))
            if f > 0.0:
                cover += f
                loss += f * (1.0 - fixed_speed_thrust_ratio(speed, v0, vp))
        if cover > 1.0:
            loss /= cover
        factors.append(1.0 - loss)
    return tuple(factors)


def merge_wake_factors(
    factors: Sequence[float],
    separation_m: float,
    start_m: float = WAKE_MERGE_START_M,
    end_m: float = WAKE_MERGE_END_M,
) -> tuple[float, ...]:
    """Per-rotor factors blended toward their mean as the upper's jets merge (see above).

    ``separation_m``: how far the upper vehicle's rotor plane is above the lower's. The mean,
    hence the total thrust loss, is unchanged; only its spread over the rotors shrinks.
    """
    if not factors:
        return ()
    w = min(max((separation_m - start_m) / (end_m - start_m), 0.0), 1.0)
    # left to right, as sum() adds on Python 3.11 (3.12's sum() compensates floats, not numpy's)
    total = 0.0
    for f in factors:
        total += f
    mean = total / len(factors)
    return tuple((1.0 - w) * f + w * mean for f in factors)


def wake_thrust_factor(
    separation_m: float,
    lateral_offset_m: float,
    upper_thrust_n: float,
    lower_clean_thrust_n: float,
    k_thrust: float,
    prop: Propeller = HORC_PROP,
    rho: float = RHO_LAB,
    mixing_rate: float = WAKE_SPREAD_RATE,
    mixing_onset_m: float = WAKE_MIXING_ONSET_M,
) -> float:
    """`wake_thrust_factors` for one upper rotor and one lower rotor.

    ``separation_m`` is how far the upper disk is above the lower one (negative: below).
    """
    return wake_thrust_factors(
        [(lateral_offset_m, 0.0, separation_m)],
        [upper_thrust_n],
        [(0.0, 0.0, 0.0)],
        [lower_clean_thrust_n],
        k_thrust,
        prop,
        rho,
        mixing_rate,
        mixing_onset_m,
    )[0]
