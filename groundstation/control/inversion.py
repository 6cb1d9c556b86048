r"""Small-angle inversion: desired acceleration → roll, pitch, collective thrust (eq. 4.2–4.4).

Derivation (frames of THESIS-NOTES §1: inertial z up, body FLU with thrust along +z_b,
Z-Y-X Euler angles φ roll, θ pitch, ψ yaw). Translation (2.2) is

    m a = −m g e3 + T R(φ, θ, ψ) e3,

and the thrust direction is the third column of R (2.1):

    R e3 = [cφ sθ cψ + sφ sψ,  cφ sθ sψ − sφ cψ,  cφ cθ].

For small φ, θ (cos ≈ 1, sin ≈ angle, products of small angles dropped) and T ≈ m g in the
horizontal terms:

    R e3 ≈ [θ cψ + φ sψ,  θ sψ − φ cψ,  1]
    a_x ≈ g (θ cψ + φ sψ),   a_y ≈ g (θ sψ − φ cψ),   a_z = T/m − g.

Rotating the horizontal equations by the known yaw ψ separates them:

    a_x cψ + a_y sψ = g θ        →  θ_des = (a_x cψ + a_y sψ) / g
    a_x sψ − a_y cψ = g φ        →  φ_des = (a_x sψ − a_y cψ) / g
                                    T_des = m (g + a_z)

The thesis prints φ_des = (a_x cψ − a_y sψ)/g [fix in THESIS-NOTES §4]. It is the correct
formula evaluated at π/2 − ψ instead of ψ, so it is wrong at every heading (even at ψ = 0 it
rolls in answer to an x demand); tests/groundstation/control/test_control.py shows it failing on
the exact plant.
Sanity check at ψ = 0: positive pitch tilts thrust toward +x, positive roll tilts it toward −y
(right-hand rotation about +x_b), hence φ = −a_y/g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from groundstation.control.errors import ControlError
from groundstation.control.pd import ArrayLike3, floats3

G_STANDARD = 9.81  # gravitational acceleration used by the thesis [m/s²]


@dataclass(frozen=True)
class AttitudeThrust:
    """Attitude and collective thrust command, body frame, before limits."""

    roll: float  # φ_des [rad]
    pitch: float  # θ_des [rad]
    thrust_n: float  # T_des, total over all rotors [N]


def invert_small_angle(
    a_des: ArrayLike3, yaw: float, mass_kg: float, g: float = G_STANDARD
) -> AttitudeThrust:
    """Roll, pitch [rad] and thrust [N] that produce `a_des` [m/s², inertial, z up] at yaw
    `yaw` [rad], to first order in the tilt (see the module docstring for the derivation)."""
    if not (mass_kg > 0.0 and math.isfinite(mass_kg)):
        raise ControlError(f"mass_kg must be finite and > 0, got {mass_kg}")
    if not (g > 0.0 and math.isfinite(g)):
        raise ControlError(f"g must be finite and > 0, got {g}")
    if not math.isfinite(yaw):
        raise ControlError(f"yaw must be finite, got {yaw}")
    ax, ay, az = floats3(a_des, "a_des")
    c, s = math.cos(yaw), math.sin(yaw)
    pitch = (ax * c + ay * s) / g
    roll = (ax * s - ay * c) / g
    thrust = mass_kg * (g + az)
    return AttitudeThrust(roll=roll, pitch=pitch, thrust_n=thrust)
