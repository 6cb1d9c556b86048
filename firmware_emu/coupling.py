"""Mid-flight coupling: the coupled rigid body, magnet capture and momentum transfer.

Thesis 2.2 (eqs. 2.7–2.13), 2.3.1 (mechanism) and 2.3.2 (impact model, 2.14–2.17);
THESIS-NOTES §7. Vehicle 1 is the upper (chase) vehicle, vehicle 2 the lower one.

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
from dataclasses import dataclass
from enum import Enum

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from firmware_emu.vehicles import G, Rotor, VehicleParams

INCH_M = 0.0254
LBF_N = 4.4482216152605

HORC_HEIGHT_M = 0.11  # HORC quad height, thesis table 4.3 (0.26 × 0.26 × 0.11 m)
# Linkage offset: vertical distance between the two vehicles' CGs when coupled. With CGs at
# mid-height, 0.11 m would put the upper's battery on the lower's props; 0.15 m leaves 40 mm for
# the two magnet stand-offs on the #8-32 rods (thesis 2.3.1, adjustable) and puts the lower disks
# 0.15 m = 2.4 rotor radii below the upper ones, where the slipstream is 96 % contracted
# (aero.slipstream), the thesis's assumption that the lower works in the vena contracta.
DEFAULT_LINKAGE_OFFSET_M = 0.15


_GAP_TOL_M = 1e-9  # geometric rounding tolerance on the face gap [m]


class CouplingError(ValueError):
    """Two vehicles cannot be coupled as asked; the message says what to change."""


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


def rot_z(yaw_rad: float) -> np.ndarray:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew(v: npt.ArrayLike) -> np.ndarray:
    """[v×] of thesis 2.10."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _parallel_axis(m: float, d: np.ndarray) -> np.ndarray:
    return m * (float(d @ d) * np.eye(3) - np.outer(d, d))


def _vec(a: npt.ArrayLike) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in np.asarray(a, dtype=float))
    return (x, y, z)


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
    a = 0.5 * (0.5 * vehicle_height_m + 0.5 * offset_m)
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

    rotors = [Rotor(_vec(np.asarray(r.position_m) - c), r.spin) for r in upper.rotors]
    n_u = len(rotors)
    if lower_active:
        for r in lower.rotors:
            rotors.append(Rotor(_vec(Rz @ np.asarray(r.position_m) + r_l - c), r.spin))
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
            upper.name, upper.mass_kg, ma, _vec(r_u - c), _vec(g_u), 0.0, tuple(range(n_u)), True
        ),
        lower=Member(
            lower.name,
            lower.mass_kg,
            ma,
            _vec(r_l - c),
            _vec(g_l),
            relative_yaw_rad,
            lower_idx,
            lower_active,
        ),
        inertia_full_kg_m2=tuple(_vec(row) for row in I),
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


# ---------------------------------------------------------------------------
# Impact model (thesis 2.14–2.17)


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
    if 0.0 < g0 - assembly.range_m <= _GAP_TOL_M:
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
        v_d_inertial_m_s=_vec(R @ np.array([0.0, 0.0, v_d])),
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
# Capture envelope and capture attempt


@dataclass(frozen=True)
class CaptureEnvelope:
    """Limits within which the magnets capture and hold (derived in `capture_envelope`)."""

    range_m: float  # face gap at which the pull starts
    lateral_max_m: float  # magnet-axis miss distance at contact
    tilt_max_rad: float  # angle between the two vehicles' z axes
    impact_speed_max_m_s: float  # closing speed at contact above which they bounce apart
    closing_speed_max_m_s: float  # the same expressed as approach speed at the range
    hold_force_n: float  # pull the contact must still give: hold_safety × lower weight


def capture_envelope(
    assembly: CouplingAssembly,
    lower_mass_kg: float,
    restitution: float = 0.5,
    hold_safety: float = 2.0,
) -> CaptureEnvelope:
    """Capture limits from the magnet geometry and the lower's weight (no landing guides).

    * Hold criterion: after contact the magnets must hold the lower as dead weight with margin,
      ``pull ≥ hold_safety × m2 g`` (2: one extra g for manoeuvres; estimate).
    * Lateral: pull ∝ overlapping face area (`CouplingAssembly.holding_force`); the largest miss
      meeting the hold criterion (≈ 1.06 magnet radii, 15 mm, for a 0.57 kg lower).
    * Tilt: tilted faces meet at one edge with a mean gap ``r_magnet · sin β``; the pull at that gap
      must meet the hold criterion to lift the lower flush, ``F(r sin β) ≥ hold`` (≈ 11°).
    * Speed: the lower rebounds at ``e · v_impact`` (restitution e = 0.5, estimate for magnets on
      fibreglass plates with flexible rods) and escapes the well if that exceeds
      ``sqrt(2 W(range)/m2)`` (well depth W, upper holding station): ``v_impact ≤ v_esc / e``.
    """
    weight = lower_mass_kg * G
    hold = hold_safety * weight
    Fc = assembly.pull_at_contact_n
    if Fc <= hold:
        raise CouplingError(
            f"magnet pull {Fc:.1f} N cannot hold {hold_safety} × the lower's weight "
            f"{weight:.1f} N; "
            "use a stronger magnet or a lighter lower vehicle"
        )
    lateral = brentq(lambda d: assembly.holding_force(d) - hold, 0.0, assembly.magnet_diameter_m)
    gap = assembly.softening_m * (math.sqrt(Fc / hold) - 1.0)
    tilt = math.asin(min(1.0, gap / (0.5 * assembly.magnet_diameter_m)))
    v_esc = math.sqrt(2.0 * assembly.magnet_work(assembly.range_m) / lower_mass_kg)
    v_imp = v_esc / restitution
    return CaptureEnvelope(
        range_m=assembly.range_m,
        lateral_max_m=float(lateral),
        tilt_max_rad=tilt,
        impact_speed_max_m_s=v_imp,
        closing_speed_max_m_s=math.sqrt(max(0.0, v_imp * v_imp - v_esc * v_esc)),
        hold_force_n=hold,
    )


class CaptureFailure(Enum):
    OUT_OF_RANGE = "faces farther apart than the magnet's range"
    WRONG_SIDE = "lower's magnet is above the upper's (gap < 0)"
    TILT = "relative tilt too large to seat the faces"
    LATERAL_MISS = "magnet axes too far apart"
    LATERAL_DRIFT = "lateral relative speed carries the magnets apart during pull-in"
    ESCAPED = "separating too fast: the lower leaves the magnet's range"
    BOUNCE = "closing too fast: the lower bounces out of the magnet's well"


@dataclass(frozen=True, eq=False)
class RigidState:
    """Position [m], velocity [m/s] (inertial) and body→inertial rotation of one vehicle's CG."""

    position_m: np.ndarray
    velocity_m_s: np.ndarray
    attitude: np.ndarray

    @staticmethod
    def of(position: npt.ArrayLike, velocity: npt.ArrayLike, attitude: npt.ArrayLike) -> RigidState:
        return RigidState(
            np.asarray(position, dtype=float).reshape(3),
            np.asarray(velocity, dtype=float).reshape(3),
            np.asarray(attitude, dtype=float).reshape(3, 3),
        )


@dataclass(frozen=True, eq=False)
class CaptureResult:
    """Outcome of `attempt_capture`; metrics are filled whether or not it succeeded."""

    success: bool
    reason: CaptureFailure | None
    message: str
    gap_m: float  # face gap along the upper's z_b
    miss_m: float  # magnet-axis lateral distance now
    final_miss_m: float  # ... at contact, after drifting for the pull-in time (nan if none)
    relative_speed_m_s: float  # |v2 − v1|
    closing_speed_m_s: float  # (v2 − v1) along the upper's z_b, positive closing
    lateral_speed_m_s: float
    tilt_rad: float
    relative_yaw_rad: float  # lower's yaw relative to the upper's body axes
    envelope: CaptureEnvelope
    disturbance: Disturbance | None
    v3_m_s: np.ndarray | None  # initial velocity of the coupled body (combined CG)
    position_m: np.ndarray | None  # initial position of the combined CG (upper holds station)
    coupled: CoupledBody | None


def attempt_capture(
    upper: VehicleParams,
    lower: VehicleParams,
    upper_state: RigidState,
    lower_state: RigidState,
    *,
    offset_m: float = DEFAULT_LINKAGE_OFFSET_M,
    assembly: CouplingAssembly = DEFAULT_ASSEMBLY,
    lower_active: bool = True,
    vehicle_height_m: float = HORC_HEIGHT_M,
    restitution: float = 0.5,
    hold_safety: float = 2.0,
) -> CaptureResult:
    """Decide whether the magnets capture now and, if so, the coupled body and its initial state.

    Magnet faces sit ``offset_m/2`` below the upper's CG and above the lower's, on their z axes.
    Measured in the upper's body frame: gap, miss, relative velocity, tilt and relative yaw. Checks
    in order: range/side, tilt, miss, then the pull-in (`capture_disturbance`) for escape, bounce
    and lateral drift (``miss + v_lat · t_contact``). On success the lower seats concentrically
    (the discs self-centre; a residual offset within the limit is neglected) at the measured
    relative yaw; the coupled body starts at the upper's attitude, with its CG placed by the
    station-holding upper and velocity V3 from `momentum_transfer` (group masses). Angular
    momentum is not transferred: the caller chooses the coupled body's initial rates.
    """
    R1, R2 = upper_state.attitude, lower_state.attitude
    m1 = upper.mass_kg + assembly.mass_kg
    m2 = lower.mass_kg + assembly.mass_kg
    env = capture_envelope(assembly, m2, restitution, hold_safety)
    f1 = upper_state.position_m + R1 @ np.array([0.0, 0.0, -0.5 * offset_m])
    f2 = lower_state.position_m + R2 @ np.array([0.0, 0.0, 0.5 * offset_m])
    d = R1.T @ (f2 - f1)
    gap = float(-d[2])
    miss_vec = d[:2]
    v_rel = R1.T @ (lower_state.velocity_m_s - upper_state.velocity_m_s)
    M = R1.T @ R2
    tilt = math.acos(max(-1.0, min(1.0, float(M[2, 2]))))
    yaw = math.atan2(float(M[1, 0]), float(M[0, 0]))
    metrics = {
        "gap_m": gap,
        "miss_m": float(np.hypot(*miss_vec)),
        "relative_speed_m_s": float(np.linalg.norm(v_rel)),
        "closing_speed_m_s": float(v_rel[2]),
        "lateral_speed_m_s": float(np.hypot(v_rel[0], v_rel[1])),
        "tilt_rad": tilt,
        "relative_yaw_rad": yaw,
    }

    def fail(
        reason: CaptureFailure,
        detail: str,
        dist: Disturbance | None = None,
        final_miss: float = math.nan,
    ) -> CaptureResult:
        return CaptureResult(
            False,
            reason,
            f"{reason.value}: {detail}",
            final_miss_m=final_miss,
            envelope=env,
            disturbance=dist,
            v3_m_s=None,
            position_m=None,
            coupled=None,
            **metrics,
        )

    if gap > env.range_m + _GAP_TOL_M:
        return fail(
            CaptureFailure.OUT_OF_RANGE, f"gap {gap * 1e3:.1f} mm > {env.range_m * 1e3:.0f} mm"
        )
    if gap < 0.0:
        return fail(CaptureFailure.WRONG_SIDE, f"gap {gap * 1e3:.1f} mm")
    if tilt > env.tilt_max_rad:
        return fail(
            CaptureFailure.TILT,
            f"{math.degrees(tilt):.1f}° > {math.degrees(env.tilt_max_rad):.1f}°",
        )
    if metrics["miss_m"] > env.lateral_max_m:
        return fail(
            CaptureFailure.LATERAL_MISS,
            f"{metrics['miss_m'] * 1e3:.1f} mm > {env.lateral_max_m * 1e3:.1f} mm",
        )
    dist = capture_disturbance(assembly, m2, R1, gap, float(v_rel[2]))
    if not dist.captured:
        return fail(CaptureFailure.ESCAPED, f"closing speed {v_rel[2]:.2f} m/s", dist)
    final_miss = float(np.hypot(*(miss_vec + v_rel[:2] * dist.time_to_contact_s)))
    if dist.impact_speed_m_s > env.impact_speed_max_m_s:
        return fail(
            CaptureFailure.BOUNCE,
            f"impact {dist.impact_speed_m_s:.2f} m/s > {env.impact_speed_max_m_s:.2f} m/s",
            dist,
            final_miss,
        )
    if final_miss > env.lateral_max_m:
        return fail(
            CaptureFailure.LATERAL_DRIFT,
            f"{final_miss * 1e3:.1f} mm at contact > {env.lateral_max_m * 1e3:.1f} mm",
            dist,
            final_miss,
        )
    body = couple_bodies(
        upper, lower, offset_m, yaw, lower_active, assembly, vehicle_height_m=vehicle_height_m
    )
    v3 = momentum_transfer(
        m1, upper_state.velocity_m_s, m2, lower_state.velocity_m_s, dist.v_d_inertial_m_s
    )
    p_c = upper_state.position_m - R1 @ np.asarray(body.upper.cg_offset_m)
    return CaptureResult(
        True,
        None,
        "captured",
        final_miss_m=final_miss,
        envelope=env,
        disturbance=dist,
        v3_m_s=v3,
        position_m=p_c,
        coupled=body,
        **metrics,
    )
