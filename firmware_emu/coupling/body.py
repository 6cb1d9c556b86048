"""Mid-flight coupling: the coupling assembly and the coupled rigid body.

Thesis 2.2 (eqs. 2.7–2.13) and 2.3.1 (mechanism); THESIS-NOTES §7. The magnet capture (2.3.2,
eqs. 2.14–2.17) is in `firmware_emu.coupling.capture`. Vehicle 1 is the upper (chase) vehicle,
vehicle 2
the lower one.

Exact model used here (THESIS-NOTES §7 [fix]): after coupling the stack is ONE rigid body about
its COMBINED centre of gravity, with parallel-axis inertia and every rotor's thrust applied at its
own position. Its body axes are the upper vehicle's; the lower vehicle's axes are rotated by
the relative yaw ψ_rel about z (``R_lower = R_body · R_z(ψ_rel)``). Gravity then exerts no moment
about the CG; the thesis instead writes Euler's equation about vehicle 1's CG and adds the
gravity moment of the offset mass, M2 = [r×] Rᵀ [0, 0, −m2 g] (2.11), dropping the term
``m_T r_cg × a_1`` of the accelerating reference point. `thesis_offset_moment` and
`gravity_moment_about` show the two agree on the moment of the weight, and the tests show where
the dynamics part. Pure functions and frozen data; SI units; z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from firmware_emu.coupling.errors import CouplingError
from firmware_emu.physics.rotations import rot_z, skew, vec3
from firmware_emu.physics.vehicles import G, Rotor, VehicleParams

INCH_M = 0.0254
LBF_N = 4.4482216152605

HORC_HEIGHT_M = 0.11  # HORC quad height, thesis table 4.3 (0.26 × 0.26 × 0.11 m)
# Linkage offset: vertical distance between the two vehicles' CGs when coupled. With CGs at
# mid-height, 0.11 m would put the upper's battery on the lower's props; 0.15 m leaves 40 mm for
# the two magnet stand-offs on the #8-32 rods (thesis 2.3.1, adjustable) and puts the lower disks
# 0.15 m = 2.4 rotor radii below the upper ones, where the slipstream is 96 % contracted
# (wake.slipstream), the thesis's assumption that the lower works in the vena contracta.
DEFAULT_LINKAGE_OFFSET_M = 0.15
# Products of inertia the diagonal-only plant may drop, relative to the largest principal
# moment: rounding only (the vertical linkage gives ~1e-20 kg·m², 1e-18 of the moments).
DIAGONAL_REL_TOL = 1e-10


@dataclass(frozen=True)
class CouplingAssembly:
    """One coupling assembly (each vehicle carries one), thesis 2.3.1 and fig. 2.3.

    Magnet force (thesis 2.14, point-pole inverse square) softened so it is finite at contact:
    ``F(δ) = F_c (δ0/(δ + δ0))²`` for face gap 0 ≤ δ ≤ range, 0 beyond.

    * ``mass_kg`` 50 g per assembly (thesis: "approximately 50 grams"), a point mass on the
      vehicle's z axis midway along its stand-off (its own inertia, ~1e-5 kg·m², is neglected).
    * magnet 1⅛ inch (28.6 mm) NdFeB disc, < 8 g, ~7 lbf = 31.1 N pull (thesis). 8 g at
      7.5 g/cm³ over a 28.6 mm face is a 1.7 mm (≈ 1/16 inch) thin disc.
    * ``softening_m`` δ0 = 4 mm (estimate): a thin disc's pull falls to about half at a gap of
      its thickness; the inverse square halves at δ = (√2 − 1) δ0, so δ0 = 1.66 mm/0.414 ≈ 4 mm.
    * ``range_m`` 50 mm (chosen): there F = 0.17 N, 3 % of the lower vehicle's 5.6 N weight, so
      the truncated tail (7 % of the well's energy) is negligible next to the thrust noise.
    """

    mass_kg: float = 0.050
    magnet_diameter_m: float = 1.125 * INCH_M
    magnet_mass_kg: float = 0.008
    pull_at_contact_n: float = 7.0 * LBF_N
    softening_m: float = 0.004
    range_m: float = 0.050

    def magnet_force(self, gap_m: float) -> float:
        """Attraction [N] at face gap δ (contact value below 0, zero beyond the range)."""
        if gap_m > self.range_m:
            return 0.0
        d0 = self.softening_m
        return self.pull_at_contact_n * (d0 / (max(gap_m, 0.0) + d0)) ** 2

    def magnet_work(self, gap_m: float) -> float:
        """∫₀^δ F dδ' [J]: energy the magnet gives closing from gap δ to contact (δ ≤ range)."""
        d = min(max(gap_m, 0.0), self.range_m)
        d0 = self.softening_m
        return self.pull_at_contact_n * d0 * d / (d + d0)

    def holding_force(self, lateral_m: float) -> float:
        """Pull at contact with the magnet axes ``lateral_m`` apart [N].

        Taken proportional to the overlapping face area of the two equal discs.
        """
        x = min(abs(lateral_m) / self.magnet_diameter_m, 1.0)
        overlap = 2.0 / math.pi * (math.acos(x) - x * math.sqrt(1.0 - x * x))
        return self.pull_at_contact_n * overlap


DEFAULT_ASSEMBLY = CouplingAssembly()


# ---------------------------------------------------------------------------
# The coupled rigid body


def _parallel_axis(m: float, d: np.ndarray) -> np.ndarray:
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


@dataclass(frozen=True)
class Member:
    """One vehicle inside a coupled body. Vectors are in the coupled body frame [m]."""

    name: str
    vehicle_mass_kg: float
    assembly_mass_kg: float
    cg_offset_m: tuple[float, float, float]  # the vehicle's own CG from the combined CG
    group_cg_m: tuple[float, float, float]  # vehicle + its assembly, from the combined CG
    yaw_rad: float  # its body axes = coupled axes rotated by this about z
    rotor_indices: tuple[int, ...]  # its rotors in CoupledBody.params.rotors (empty if passive)
    active: bool

    @property
    def group_mass_kg(self) -> float:
        return self.vehicle_mass_kg + self.assembly_mass_kg

    def attitude(self, body_attitude: npt.ArrayLike) -> np.ndarray:
        """This vehicle's body→inertial rotation, what its IMU sees: ``R · R_z(yaw)``."""
        return np.asarray(body_attitude, dtype=float) @ rot_z(self.yaw_rad)

    def rates(self, body_rates: npt.ArrayLike) -> np.ndarray:
        """The shared angular velocity in this vehicle's body frame: ``R_z(yaw)ᵀ ω``."""
        return rot_z(self.yaw_rad).T @ np.asarray(body_rates, dtype=float)

    def position(self, body_position: npt.ArrayLike, body_attitude: npt.ArrayLike) -> np.ndarray:
        """Inertial position of this vehicle's CG."""
        R = np.asarray(body_attitude, dtype=float)
        return np.asarray(body_position, dtype=float) + R @ np.asarray(self.cg_offset_m)

    def velocity(
        self, body_velocity: npt.ArrayLike, body_rates: npt.ArrayLike, body_attitude: npt.ArrayLike
    ) -> np.ndarray:
        """Inertial velocity of this vehicle's CG: ``v + R (ω × r)``."""
        R = np.asarray(body_attitude, dtype=float)
        w = np.asarray(body_rates, dtype=float)
        return np.asarray(body_velocity, dtype=float) + R @ np.cross(w, self.cg_offset_m)


@dataclass(frozen=True)
class CoupledBody:
    """A coupled stack: integrator parameters plus what belongs to whom.

    ``params`` has its origin at the combined CG and the upper's body axes; its
    ``inertia_kg_m2`` is the diagonal of ``inertia_full_kg_m2``, the full parallel-axis tensor.
    The plant (`dynamics.Plant`) integrates principal axes only: build it from
    `integrator_params`, which refuses a tensor with products of inertia instead of dropping them.
    Products appear only with a lateral linkage offset or, at a relative yaw that is not a
    multiple of 90°, a vehicle with Ixx ≠ Iyy; the world's captures seat the lower on the upper's
    axis and every registered vehicle has Ixx = Iyy, so they never do there (tests show it).
    """

    params: VehicleParams
    upper: Member
    lower: Member
    inertia_full_kg_m2: tuple[tuple[float, float, float], ...]
    offset_m: float

    @property
    def off_diagonal_max_kg_m2(self) -> float:
        """Largest |product of inertia|, which the diagonal-only integrator drops (0 on z axis)."""
        I = np.asarray(self.inertia_full_kg_m2)
        return float(np.max(np.abs(I - np.diag(np.diag(I)))))

    def integrator_params(self) -> VehicleParams:
        """``params`` for the diagonal-inertia integrator, after checking nothing is dropped.

        Raises `CouplingError` if a product of inertia exceeds ``DIAGONAL_REL_TOL`` × the largest
        principal moment (the plant would silently integrate the wrong rotation dynamics).
        """
        I = np.asarray(self.inertia_full_kg_m2)
        off = self.off_diagonal_max_kg_m2
        if off > DIAGONAL_REL_TOL * float(np.max(np.abs(np.diag(I)))):
            raise CouplingError(
                f"the coupled inertia has products of inertia up to {off:.3e} kg·m² (lateral "
                "linkage offset, or a relative yaw with Ixx ≠ Iyy); the plant integrates "
                "diagonal inertia only and would drop them: couple on the vertical axis with "
                "vehicles of Ixx = Iyy, or give dynamics.Plant the full tensor"
            )
        return self.params

    @property
    def rotor_owner(self) -> tuple[str, ...]:
        """For each rotor of ``params``: "upper" or "lower"."""
        owner = {i: "upper" for i in self.upper.rotor_indices}
        owner.update({i: "lower" for i in self.lower.rotor_indices})
        return tuple(owner[i] for i in range(self.params.n_rotors))


def couple_bodies(
    upper: VehicleParams,
    lower: VehicleParams,
    offset_m: float = DEFAULT_LINKAGE_OFFSET_M,
    relative_yaw_rad: float = 0.0,
    lower_active: bool = True,
    assembly: CouplingAssembly = DEFAULT_ASSEMBLY,
    *,
    lateral_offset_m: tuple[float, float] = (0.0, 0.0),
    vehicle_height_m: float = HORC_HEIGHT_M,
) -> CoupledBody:
    """Rigid body of ``upper`` with ``lower`` hanging ``offset_m`` below it (CG to CG).

    Geometry in the upper's body frame (origin at its CG): lower CG at
    ``(lateral_offset_m, −offset_m)``; each assembly a point mass on its vehicle's z axis at
    ``(vehicle_height/2 + offset/2)/2`` from its vehicle's CG, toward the other vehicle (the middle
    of its stand-off; 0.065 m for the defaults). Each vehicle's ``inertia_kg_m2`` is taken as
    principal about its own CG. Lower inertia in the coupled frame: ``R_z I R_zᵀ``. Rotors keep
    their spin; lower rotor hubs are ``R_z p + r_lower``. A passive lower (``lower_active=False``)
    contributes mass and inertia but no rotors: 4 rotors, dead weight (thesis 2.7 remark).
    Linear drag coefficients add. The integrator applies one k_thrust/k_torque/motor to every
    rotor, so an active lower must match the upper's; otherwise `CouplingError`.
    """
    if offset_m < vehicle_height_m:
        raise CouplingError(
            f"offset {offset_m} m is less than the vehicle height {vehicle_height_m} m: the "
            "vehicles would overlap; lengthen the linkage"
        )
    if lower_active and not (
        math.isclose(upper.k_thrust, lower.k_thrust, rel_tol=1e-9)
        and math.isclose(upper.k_torque, lower.k_torque, rel_tol=1e-9)
        and upper.motor == lower.motor
    ):
        raise CouplingError(
            f"{upper.name} and {lower.name} have different k_thrust, k_torque or motor models; "
            "the integrator uses one set for all rotors: give both the same rotor constants, "
            "or couple with lower_active=False"
        )
    a = assembly_arm_m(offset_m, vehicle_height_m)
    r_u = np.zeros(3)
    r_l = np.array([lateral_offset_m[0], lateral_offset_m[1], -offset_m])
    r_au = np.array([0.0, 0.0, -a])
    r_al = r_l + np.array([0.0, 0.0, a])
    ma = assembly.mass_kg
    m_total = upper.mass_kg + lower.mass_kg + 2.0 * ma
    c = (upper.mass_kg * r_u + lower.mass_kg * r_l + ma * (r_au + r_al)) / m_total

    Rz = rot_z(relative_yaw_rad)
    I = (
        np.diag(upper.inertia_kg_m2)
        + _parallel_axis(upper.mass_kg, r_u - c)
        + Rz @ np.diag(lower.inertia_kg_m2) @ Rz.T
        + _parallel_axis(lower.mass_kg, r_l - c)
        + _parallel_axis(ma, r_au - c)
        + _parallel_axis(ma, r_al - c)
    )
    I = 0.5 * (I + I.T)

    rotors = [Rotor(vec3(np.asarray(r.position_m) - c), r.spin) for r in upper.rotors]
    n_u = len(rotors)
    if lower_active:
        for r in lower.rotors:
            rotors.append(Rotor(vec3(Rz @ np.asarray(r.position_m) + r_l - c), r.spin))
    lower_idx = tuple(range(n_u, len(rotors)))

    g_u = (upper.mass_kg * r_u + ma * r_au) / (upper.mass_kg + ma) - c
    g_l = (lower.mass_kg * r_l + ma * r_al) / (lower.mass_kg + ma) - c
    drag = tuple(du + dl for du, dl in zip(upper.drag_kg_s, lower.drag_kg_s, strict=True))
    params = VehicleParams(
        name="coupled",
        mass_kg=m_total,
        inertia_kg_m2=(float(I[0, 0]), float(I[1, 1]), float(I[2, 2])),
        k_thrust=upper.k_thrust,
        k_torque=upper.k_torque,
        rotors=tuple(rotors),
        motor=upper.motor,
        drag_kg_s=(drag[0], drag[1], drag[2]),
        source=f"coupling.couple_bodies({upper.name} over {lower.name})",
        notes=(
            f"offset {offset_m} m, relative yaw {relative_yaw_rad:.4f} rad, lower "
            f"{'active' if lower_active else 'passive'}, 2 × {ma} kg assemblies; "
            "origin at the combined CG, upper's body axes"
        ),
    )
    return CoupledBody(
        params=params,
        upper=Member(
            upper.name, upper.mass_kg, ma, vec3(r_u - c), vec3(g_u), 0.0, tuple(range(n_u)), True
        ),
        lower=Member(
            lower.name,
            lower.mass_kg,
            ma,
            vec3(r_l - c),
            vec3(g_l),
            relative_yaw_rad,
            lower_idx,
            lower_active,
        ),
        inertia_full_kg_m2=tuple(vec3(row) for row in I),
        offset_m=offset_m,
    )


def thesis_offset_moment(r_cg: npt.ArrayLike, R: npt.ArrayLike, m2: float) -> np.ndarray:
    """Thesis 2.11: ``M2 = [r_cg×] Rᵀ [0, 0, −m2 g]`` [N·m], body frame of vehicle 1.

    ``r_cg``: CG of the offset mass m2 from vehicle 1's CG, in vehicle 1's body frame.
    """
    Rm = np.asarray(R, dtype=float)
    return skew(r_cg) @ Rm.T @ np.array([0.0, 0.0, -m2 * G])


def gravity_moment_about(body: CoupledBody, point_m: npt.ArrayLike, R: npt.ArrayLike) -> np.ndarray:
    """Moment of the whole stack's weight about ``point_m`` (coupled frame) [N·m].

    Weight acts at the combined CG (the origin): ``(0 − p) × Rᵀ [0, 0, −m_T g]``. About the CG
    it is zero; about vehicle 1's CG it is the thesis's M2.
    """
    Rm = np.asarray(R, dtype=float)
    p = np.asarray(point_m, dtype=float)
    return np.cross(-p, Rm.T @ np.array([0.0, 0.0, -body.params.mass_kg * G]))


def assembly_arm_m(offset_m: float, vehicle_height_m: float = HORC_HEIGHT_M) -> float:
    """Distance of an assembly's point mass from its vehicle's CG along z [m] (mid stand-off)."""
    return 0.5 * (0.5 * vehicle_height_m + 0.5 * offset_m)


def with_assembly(
    params: VehicleParams,
    assembly: CouplingAssembly = DEFAULT_ASSEMBLY,
    offset_m: float = DEFAULT_LINKAGE_OFFSET_M,
    vehicle_height_m: float = HORC_HEIGHT_M,
) -> VehicleParams:
    """A vehicle carrying its coupling assembly, for flight before coupling.

    Mass adds; the assembly is the point mass of `couple_bodies`, ``a = assembly_arm_m`` from the
    vehicle's CG on its z axis, so roll/pitch inertia about the group CG grows by
    ``m_v m_a/(m_v + m_a) a²`` (2.1e-4 kg·m², +16 % for the HORC quad). The group CG's shift
    (``m_a a/(m_v + m_a)``, 5.7 mm) is not modelled: the state stays the vehicle's CG, which is
    what motion capture tracks and what `couple_bodies` places. Rotors and drag are unchanged.
    """
    m_v, m_a = params.mass_kg, assembly.mass_kg
    a = assembly_arm_m(offset_m, vehicle_height_m)
    d = m_v * m_a / (m_v + m_a) * a * a
    ixx, iyy, izz = params.inertia_kg_m2
    return replace(
        params,
        name=f"{params.name}+assembly",
        mass_kg=m_v + m_a,
        inertia_kg_m2=(ixx + d, iyy + d, izz),
        source=f"{params.source}; plus a {m_a} kg coupling assembly (coupling.with_assembly)",
    )
