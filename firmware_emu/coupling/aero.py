"""Rotor aerodynamics of the coupled stack: momentum theory and the upper vehicle's wake.

Thesis 2.3.3 (eqs. 2.18–2.25, table 2.2) and its source, Leishman, *Principles of Helicopter
Aerodynamics* (2006), ch. 2 (momentum theory, coaxial rotors) and ch. 3 (blade element momentum
theory, BEMT). All functions are pure; SI units; one-dimensional, steady, incompressible,
inviscid flow, as the thesis assumes.

Three results:

* hover momentum theory: ``v_i = sqrt(T/(2 ρ A))`` (the thesis's 2.24 misprints it without the
  root, THESIS-NOTES §7 [fix]), ``P = T^{3/2}/sqrt(2 ρ A)``, and in climb
  ``T = 2 ρ A (V + v_i) v_i``;
* the coaxial power factor (≈ 1.28 for equal thrusts) of a lower rotor working in the fully
  contracted wake of an upper one, derived exactly as Leishman §2.14 / the thesis do;
* a wake thrust-loss model: the thrust factor (≤ 1) of a lower rotor at *fixed rotor speed*
  when it sits in the slipstream of upper rotors, for the rigid-body simulation; that one is in
  `firmware_emu.coupling.wake`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_emu.coupling.errors import AeroError

R_AIR = 287.0  # specific gas constant of dry air [J/(kg·K)], thesis table 2.2
P_LAB_PA = 97.8e3  # ambient pressure [Pa], thesis table 2.2
T_LAB_K = 298.15  # 25 °C laboratory temperature [K], thesis table 2.2


def air_density(pressure_pa: float = P_LAB_PA, temperature_k: float = T_LAB_K) -> float:
    """Ideal-gas density ρ = p/(R T) [kg/m³] (thesis 2.23). Lab default ≈ 1.143 kg/m³."""
    if pressure_pa <= 0.0 or temperature_k <= 0.0:
        raise AeroError("pressure and absolute temperature must be positive (Pa, K)")
    return pressure_pa / (R_AIR * temperature_k)


RHO_LAB = air_density()  # ≈ 1.143 kg/m³; the thesis rounds to 1.14


def disk_area(diameter_m: float) -> float:
    """Actuator-disk area π d²/4 [m²]; 0.127 m (5-inch) gives 0.01267 m² (table 2.2: 0.0127)."""
    return math.pi * diameter_m**2 / 4.0


# Table 2.2 values, for reproducing the thesis's numbers.
TABLE_2_2_DISK_AREA_M2 = 0.0127  # rotor disk area [m²]
TABLE_2_2_THRUST_PER_ROTOR_N = 1.28  # hover thrust per motor [N] (5.1 N total / 4)
TABLE_2_2_RHO = 1.14  # ambient density as printed [kg/m³]


# ---------------------------------------------------------------------------
# Momentum theory (thesis 2.18–2.22, Leishman §2.2–2.6)


def induced_velocity_hover(thrust_n: float, rho: float, area_m2: float) -> float:
    """Hover induced velocity at the disk, ``v_h = sqrt(T/(2 ρ A))`` [m/s].

    The thesis prints (2.24) as ``(mg/4)/(2ρA)``, which is not even a velocity; with the root,
    table 2.2's values give 6.65 m/s, the "approximately 7 m/s" of the text.
    """
    if thrust_n < 0.0:
        raise AeroError("momentum theory here needs a non-negative thrust")
    return math.sqrt(thrust_n / (2.0 * rho * area_m2))


def ideal_power_hover(thrust_n: float, rho: float, area_m2: float) -> float:
    """Ideal induced power in hover, ``P = T^{3/2}/sqrt(2 ρ A) = T v_h`` [W] (thesis 2.22)."""
    return thrust_n * induced_velocity_hover(thrust_n, rho, area_m2)


def induced_velocity_climb(thrust_n: float, rho: float, area_m2: float, climb_m_s: float) -> float:
    """Induced velocity v_i solving ``T = 2 ρ A (V + v_i) v_i`` for climb speed V ≥ 0 [m/s].

    Root: ``v_i = −V/2 + sqrt((V/2)² + v_h²)``. Momentum theory has no valid solution in the
    vortex-ring / windmill range −2 v_h < V < 0 (Leishman §2.13), so descent is refused.
    V is the axial inflow from outside the disk, e.g. the downwash of another rotor.
    """
    if climb_m_s < 0.0:
        raise AeroError("climb speed must be ≥ 0; momentum theory is invalid in slow descent")
    v_h = induced_velocity_hover(thrust_n, rho, area_m2)
    half = 0.5 * climb_m_s
    return -half + math.sqrt(half * half + v_h * v_h)


# ---------------------------------------------------------------------------
# Coaxial rotors (thesis 2.3.3 and 2.25; Leishman §2.14, "lower rotor in the fully developed
# slipstream of the upper rotor")


@dataclass(frozen=True)
class CoaxialHover:
    """Momentum-theory solution of a coaxial pair in hover (SI units)."""

    v_upper_m_s: float  # induced velocity at the upper disk
    u_lower_m_s: float  # mass-averaged velocity through the lower disk, v_u + v_l
    v_lower_m_s: float  # velocity the lower rotor adds, v_l (the thesis's v_il)
    w_far_m_s: float  # far-wake velocity below the pair
    power_upper_w: float
    power_lower_w: float
    power_isolated_w: float  # both rotors hovering apart in quiescent air
    factor: float  # (P_u + P_l) / P_isolated; the thesis's "28 % increase" is factor − 1


def coaxial_hover(
    thrust_upper_n: float, thrust_lower_n: float, rho: float, area_m2: float
) -> CoaxialHover:
    """Coaxial pair, lower rotor in the *fully contracted* wake of the upper.

    Derivation (Leishman §2.14; thesis 2.3.3, 2.25). The upper rotor hovers in free air:
    ``T_u = 2 ρ A v_u²``; its far wake has area A/2 and speed 2 v_u (continuity and energy,
    2.18–2.20).
    The lower disk (area A) therefore sees 2 v_u + v_l over its inner half and v_l over its outer
    half, v_l being the velocity it adds uniformly. Applying 2.18–2.20 to a control volume around
    the lower rotor, whose inflow is the upper wake and whose outflow is a far wake of speed w:

    * mass (2.25): ``ṁ = ρ (A/2)(2 v_u + v_l) + ρ (A/2) v_l = ρ A (v_u + v_l) = ρ A u``;
    * momentum: ``T_l = ṁ w − ṁ_u (2 v_u) = ρ A u w − T_u``  (``ṁ_u = ρ A v_u``);
    * energy: ``P_l = T_l u = ½ ṁ w² − ½ ṁ_u (2 v_u)² = ½ ρ A u w² − T_u v_u``.

    Eliminating w = (T_u + T_l)/(ρ A u) gives the quadratic
    ``T_l u² + T_u v_u u − (T_u + T_l)²/(2 ρ A) = 0``; its positive root is u. For equal thrusts
    ``u² + v_h u − 4 v_h² = 0``, u = v_h (√17 − 1)/2 = 1.5616 v_h, and the pair needs
    ``(1 + 1.5616)/2 = 1.2808`` times the power of two isolated rotors: the thesis's 28 %.
    The factor depends only on the thrust ratio, not on ρ or A.
    """
    if thrust_upper_n <= 0.0 or thrust_lower_n <= 0.0:
        raise AeroError("coaxial_hover needs positive thrusts on both rotors")
    v_u = induced_velocity_hover(thrust_upper_n, rho, area_m2)
    total = thrust_upper_n + thrust_lower_n
    a, b, c = thrust_lower_n, thrust_upper_n * v_u, -(total**2) / (2.0 * rho * area_m2)
    u = (-b + math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    w = total / (rho * area_m2 * u)
    p_u = thrust_upper_n * v_u
    p_l = thrust_lower_n * u
    p_iso = p_u + ideal_power_hover(thrust_lower_n, rho, area_m2)
    return CoaxialHover(v_u, u, u - v_u, w, p_u, p_l, p_iso, (p_u + p_l) / p_iso)


def coaxial_power_factor(thrust_ratio: float = 1.0) -> float:
    """Power of a coaxial pair over two isolated rotors, for T_lower/T_upper = thrust_ratio.

    1.2808 at equal thrust (thesis: "a 28 % increase", Leishman's κ_int). Independent of ρ, A.
    """
    return coaxial_hover(1.0, thrust_ratio, 1.0, 1.0).factor
