"""Impact model of the magnet capture (thesis 2.3.2, eqs. 2.14–2.17).

The pull-in of the lower vehicle by the magnets (a short secondary integration, cross-checked by
work–energy), the momentum transfer that gives the coupled body's initial velocity, and the
perfectly inelastic rigid capture (`inelastic_capture`) that keeps linear AND angular momentum
and so gives its initial body rates too. Used by `firmware_emu.coupling.capture`. Pure functions and
frozen data; SI units; z up.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from firmware_emu.coupling.body import CouplingAssembly
from firmware_emu.coupling.errors import CouplingError
from firmware_emu.physics.rotations import vec3

GAP_TOL_M = 1e-9  # geometric rounding tolerance on the face gap [m]


@dataclass(frozen=True)
class Disturbance:
    """Magnet pull-in of the lower vehicle while the upper holds station (thesis 2.3.2)."""

    captured: bool  # False if the lower was separating fast enough to leave the range
    v_d_m_s: float  # velocity the magnet adds along the upper's z_b (integration)
    v_d_work_m_s: float  # the same from work–energy, sqrt(v0² + 2W/m2) − v0
    impact_speed_m_s: float  # closing speed at contact (integration)
    time_to_contact_s: float
    v_d_inertial_m_s: tuple[float, float, float]  # thesis 2.17: R [0, 0, v_d]


def capture_disturbance(
    assembly: CouplingAssembly,
    lower_mass_kg: float,
    upper_attitude: npt.ArrayLike | None = None,
    gap_m: float | None = None,
    closing_speed_m_s: float = 0.0,
) -> Disturbance:
    """Secondary simulation ``m2 δ̈ = −F(δ)`` from ``gap_m`` (default: the range) to contact.

    As the thesis assumes, the lower's thrust balances its weight and the upper holds station, so
    the only net force on the lower is the magnet's, along the upper's z_b. ``closing_speed_m_s``
    is the lower's speed toward the upper at the start (negative: separating). The thesis adds the
    magnet's velocity linearly (2.16, ``V2 = v2 + v_d``); in 1-D that is exact if
    ``v_d = v_impact − v0``. Integrated with solve_ivp (RK45, rtol 1e-10); cross-checked with
    work–energy. ``lower_mass_kg`` should include the lower's assembly.
    """
    g0 = assembly.range_m if gap_m is None else gap_m
    if 0.0 < g0 - assembly.range_m <= GAP_TOL_M:
        g0 = assembly.range_m  # rounding of the caller's geometry
    if not 0.0 <= g0 <= assembly.range_m:
        raise CouplingError(f"gap {g0} m is outside the magnet's range 0..{assembly.range_m} m")
    m2 = lower_mass_kg
    v0 = closing_speed_m_s
    R = np.eye(3) if upper_attitude is None else np.asarray(upper_attitude, dtype=float)

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        return [float(y[1]), -assembly.magnet_force(float(y[0])) / m2]

    def contact(_t: float, y: np.ndarray) -> float:
        return float(y[0])

    def escape(_t: float, y: np.ndarray) -> float:
        return float(y[0]) - assembly.range_m - 1e-9

    contact.terminal, contact.direction = True, -1  # type: ignore[attr-defined]
    escape.terminal, escape.direction = True, 1  # type: ignore[attr-defined]
    from scipy.integrate import solve_ivp  # loaded at the first contact only (~0.3 s)

    sol = solve_ivp(
        rhs,
        (0.0, 30.0),
        [g0, -v0],
        events=(contact, escape),
        rtol=1e-10,
        atol=1e-12,
        max_step=1e-3,
    )
    if len(sol.t_events[0]) == 0:
        return Disturbance(False, 0.0, 0.0, 0.0, math.inf, (0.0, 0.0, 0.0))
    v_imp = float(-sol.y_events[0][0][1])
    # work–energy: ½ m2 v_imp² = ½ m2 v0² + ∫₀^δ F (holds for a separating start too, if captured)
    v_imp_work = math.sqrt(v0 * v0 + 2.0 * assembly.magnet_work(g0) / m2)
    v_d = v_imp - v0
    return Disturbance(
        captured=True,
        v_d_m_s=v_d,
        v_d_work_m_s=v_imp_work - v0,
        impact_speed_m_s=v_imp,
        time_to_contact_s=float(sol.t_events[0][0]),
        v_d_inertial_m_s=vec3(R @ np.array([0.0, 0.0, v_d])),
    )


def momentum_transfer(
    m1: float, V1: npt.ArrayLike, m2: float, v2: npt.ArrayLike, v_d_inertial: npt.ArrayLike
) -> np.ndarray:
    """Thesis 2.15–2.16: ``m1 V1 + m2 (v2 + v_d) = (m1 + m2) V3`` → V3 [m/s], inertial.

    Use group masses (vehicle + assembly) so the coupled body's mass is m1 + m2. Momentum is not
    strictly conserved under the thesis's assumption that the upper holds station while pulled
    (its thrust supplies the impulse); the formula is the thesis's and is kept as such.
    """
    V1a, v2a, vda = (np.asarray(x, dtype=float) for x in (V1, v2, v_d_inertial))
    return (m1 * V1a + m2 * (v2a + vda)) / (m1 + m2)


# ---------------------------------------------------------------------------
# Perfectly inelastic rigid capture: linear and angular momentum


@dataclass(frozen=True, eq=False)
class BodyMotion:
    """Mass, inertia and motion of one rigid body at an instant.

    ``inertia_kg_m2`` (3 × 3) is about the body's CG in its body axes; ``attitude`` is the
    body→inertial rotation; position [m] and velocity [m/s] are the CG's, inertial; ``rates_rad_s``
    the angular velocity in body axes [rad/s].
    """

    mass_kg: float
    inertia_kg_m2: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    attitude: np.ndarray
    rates_rad_s: np.ndarray

    @staticmethod
    def of(
        mass_kg: float,
        inertia_kg_m2: npt.ArrayLike,
        position_m: npt.ArrayLike,
        velocity_m_s: npt.ArrayLike,
        attitude: npt.ArrayLike,
        rates_rad_s: npt.ArrayLike,
    ) -> BodyMotion:
        inertia = np.asarray(inertia_kg_m2, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        return BodyMotion(
            float(mass_kg),
            inertia.reshape(3, 3),
            np.asarray(position_m, dtype=float).reshape(3),
            np.asarray(velocity_m_s, dtype=float).reshape(3),
            np.asarray(attitude, dtype=float).reshape(3, 3),
            np.asarray(rates_rad_s, dtype=float).reshape(3),
        )

    def momentum(self) -> np.ndarray:
        """Linear momentum ``m v`` [kg·m/s], inertial."""
        return self.mass_kg * self.velocity_m_s

    def angular_momentum(self, point_m: npt.ArrayLike = (0.0, 0.0, 0.0)) -> np.ndarray:
        """Angular momentum about a fixed inertial point [kg·m²/s], inertial axes:
        spin ``R I ω`` plus orbital ``m (p − point) × v``."""
        r = self.position_m - np.asarray(point_m, dtype=float)
        spin = self.attitude @ (self.inertia_kg_m2 @ self.rates_rad_s)
        return spin + self.mass_kg * np.cross(r, self.velocity_m_s)

    def kinetic_energy(self) -> float:
        """``½ m v·v + ½ ωᵀ I ω`` [J]."""
        v, w = self.velocity_m_s, self.rates_rad_s
        return 0.5 * self.mass_kg * float(v @ v) + 0.5 * float(w @ self.inertia_kg_m2 @ w)


def inelastic_capture(
    bodies: Sequence[BodyMotion], inertia_kg_m2: npt.ArrayLike, attitude: npt.ArrayLike
) -> BodyMotion:
    """The one rigid body that perfectly inelastic contact makes of ``bodies``.

    The contact impulses are internal, so the combined CG does not jump and the total linear
    momentum P and angular momentum L are kept (energy is lost): CG ``c = Σ mᵢ pᵢ / M``,
    ``V = P / M``, and, about c, ``L = Σ (Rᵢ Iᵢ ωᵢ + mᵢ (pᵢ − c) × vᵢ)`` gives the body rates
    ``ω = I⁻¹ Rᵀ L`` of the combined body of inertia ``inertia_kg_m2`` (full 3 × 3 tensor about
    its CG, in its body axes ``attitude``). Its kinetic energy ``½ M V² + ½ Lᵀ (R I Rᵀ)⁻¹ L`` is
    the least any motion with this P and L can have; when ``inertia_kg_m2`` is the bodies' own
    mass distribution about c, it is at most the bodies' total.
    """
    if not bodies:
        raise CouplingError("no bodies to combine")
    m_t = sum(b.mass_kg for b in bodies)
    c = sum((b.mass_kg * b.position_m for b in bodies), np.zeros(3)) / m_t
    p = sum((b.momentum() for b in bodies), np.zeros(3))
    L = sum((b.angular_momentum(c) for b in bodies), np.zeros(3))
    inertia = np.asarray(inertia_kg_m2, dtype=float).reshape(3, 3)
    if not np.allclose(inertia, inertia.T, rtol=1e-12, atol=0.0) or np.any(
        np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) <= 0.0
    ):
        raise CouplingError(f"inertia {inertia.tolist()} is not symmetric positive definite")
    R = np.asarray(attitude, dtype=float).reshape(3, 3)
    w = np.linalg.solve(inertia, R.T @ L)
    return BodyMotion(m_t, inertia, c, p / m_t, R, w)
