"""Magnet capture: the capture envelope and the capture attempt.

Thesis 2.3.2; THESIS-NOTES §7. The impact model (pull-in disturbance, momentum transfer,
eqs. 2.14–2.17) is in `firmware_emu.coupling.impact` and re-exported here. Vehicle 1 is the upper
(chase)
vehicle, vehicle 2 the lower one. The coupled body a successful capture produces is built by
`firmware_emu.coupling.body.couple_bodies`; its initial motion (CG, V3 and body rates) follows from
linear and angular momentum (`firmware_emu.coupling.impact.inelastic_capture`). Pure functions and
frozen
data; SI units; z up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
import numpy.typing as npt

from firmware_emu.coupling.body import (
    DEFAULT_ASSEMBLY,
    DEFAULT_LINKAGE_OFFSET_M,
    HORC_HEIGHT_M,
    CoupledBody,
    CouplingAssembly,
    assembly_arm_m,
    couple_bodies,
    with_assembly,
)
from firmware_emu.coupling.errors import CouplingError
from firmware_emu.coupling.impact import (
    GAP_TOL_M,
    BodyMotion,
    Disturbance,
    capture_disturbance,
    inelastic_capture,
)
from firmware_emu.physics.vehicles import G, VehicleParams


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
    from scipy.optimize import brentq  # loaded by the coupling runs only (~0.3 s)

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
    """Position [m], velocity [m/s] (inertial), body→inertial rotation and body rates [rad/s]
    of one vehicle's CG (the point its plant state tracks)."""

    position_m: np.ndarray
    velocity_m_s: np.ndarray
    attitude: np.ndarray
    rates_rad_s: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @staticmethod
    def of(
        position: npt.ArrayLike,
        velocity: npt.ArrayLike,
        attitude: npt.ArrayLike,
        rates: npt.ArrayLike = (0.0, 0.0, 0.0),
    ) -> RigidState:
        return RigidState(
            np.asarray(position, dtype=float).reshape(3),
            np.asarray(velocity, dtype=float).reshape(3),
            np.asarray(attitude, dtype=float).reshape(3, 3),
            np.asarray(rates, dtype=float).reshape(3),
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
    position_m: np.ndarray | None  # initial position of the combined CG (at contact)
    coupled: CoupledBody | None
    # initial body rates of the coupled body (its axes = the upper's), from angular momentum
    rates_rad_s: np.ndarray | None = None
    kinetic_energy_loss_j: float = math.nan  # kinetic energy the capture dissipates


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
    relative yaw and the coupled body starts at the upper's attitude. Its initial motion is a
    perfectly inelastic rigid capture (`inelastic_capture`) of the two groups (vehicle + its
    assembly) at contact: the lower as the pull-in leaves it (moved ``gap`` along the upper's
    z_b, velocity ``v2 + v_d``, the thesis's 2.16; in the world the gap is ~0 and v_d ~0), each
    group's CG ``m_a a/(m_v + m_a)`` from its vehicle's CG toward the other (the shift
    `with_assembly` does not model in free flight), with its `with_assembly` inertia and body
    rates. The combined CG does not jump, V3 is the total momentum over m1 + m2 (equal to
    `momentum_transfer` when the rates are zero) and the body rates follow from the total
    angular momentum about the combined CG (spins plus orbital terms) and the coupled body's
    full inertia tensor.
    """
    R1, R2 = upper_state.attitude, lower_state.attitude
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
            rates_rad_s=None,
            **metrics,
        )

    if gap > env.range_m + GAP_TOL_M:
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
    before = contact_groups(
        upper, lower, upper_state, lower_state, gap, dist, offset_m, assembly, vehicle_height_m
    )
    after = inelastic_capture(before, np.asarray(body.inertia_full_kg_m2), R1)
    return CaptureResult(
        True,
        None,
        "captured",
        final_miss_m=final_miss,
        envelope=env,
        disturbance=dist,
        v3_m_s=after.velocity_m_s,
        position_m=after.position_m,
        coupled=body,
        rates_rad_s=after.rates_rad_s,
        kinetic_energy_loss_j=sum(b.kinetic_energy() for b in before) - after.kinetic_energy(),
        **metrics,
    )


def contact_groups(
    upper: VehicleParams,
    lower: VehicleParams,
    upper_state: RigidState,
    lower_state: RigidState,
    gap_m: float,
    disturbance: Disturbance,
    offset_m: float = DEFAULT_LINKAGE_OFFSET_M,
    assembly: CouplingAssembly = DEFAULT_ASSEMBLY,
    vehicle_height_m: float = HORC_HEIGHT_M,
) -> tuple[BodyMotion, BodyMotion]:
    """The two groups (vehicle + assembly) as rigid bodies at the instant of contact.

    Group CG ``m_a a/(m_v + m_a)`` along the vehicle's z axis toward the other vehicle
    (``a = assembly_arm_m``), inertia about it `with_assembly`'s, velocity ``v + R (ω × e)``.
    The lower is taken where the pull-in leaves it: moved ``gap_m`` along the upper's z_b (faces
    touching) with ``v_d`` (`Disturbance.v_d_inertial_m_s`) added to its velocity.
    """
    R1 = upper_state.attitude
    a = assembly_arm_m(offset_m, vehicle_height_m)
    out = []
    for params, st, sign, shift, v_d in (
        (upper, upper_state, -1.0, np.zeros(3), np.zeros(3)),
        (
            lower,
            lower_state,
            1.0,
            gap_m * R1[:, 2],
            np.asarray(disturbance.v_d_inertial_m_s, dtype=float),
        ),
    ):
        fly = with_assembly(params, assembly, offset_m, vehicle_height_m)
        e = np.array([0.0, 0.0, sign * assembly.mass_kg * a / fly.mass_kg])
        R = st.attitude
        out.append(
            BodyMotion.of(
                fly.mass_kg,
                fly.inertia_kg_m2,
                st.position_m + shift + R @ e,
                st.velocity_m_s + v_d + R @ np.cross(st.rates_rad_s, e),
                R,
                st.rates_rad_s,
            )
        )
    return out[0], out[1]
