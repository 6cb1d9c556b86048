"""The world's coupling mechanics: magnet pull before contact, contact, capture or bounce, the
coupled plant, member views of it, and the upper's wake on the lower (THESIS-NOTES §7).

Model, in the order the world applies it (pure functions of the plants' states):

* **Magnet approach.** While the two magnet faces are closer than the magnet's range, the pull
  ``F(|d|)`` of `CouplingAssembly.magnet_force` (inverse square in the face distance |d|) acts
  on both plants (``f_ext``), nearly along the upper's axis with a centring shear (see
  `magnet_wrench`), and its moment about each CG as ``m_ext``, both forces applied at the
  midpoint between the faces (faces ``offset/2`` along each vehicle's z axis) so that action
  and reaction share a line and the pull keeps the pair's angular momentum. The world
  integrates this at the plant rate (1 kHz) so the steep near-contact pull is resolved. This
  replaces the thesis's assumption that the upper holds station during pull-in: both vehicles
  and their controllers feel the pull, and the impulse it gives is in the plants' velocities at
  contact.
* **Contact.** When the lower face reaches the upper face plane (gap ≤ 0 along the upper's z_b)
  within ``contact_radius_m`` laterally, `capture.attempt_capture` judges the contact with the
  envelope (tilt, lateral miss, impact speed). At contact the secondary pull-in integration has
  zero length (v_d = 0), and the capture is perfectly inelastic (`impact.inelastic_capture`):
  total linear and angular momentum are conserved, kinetic energy is lost. Success: one coupled
  plant replaces the two: CG where the two groups' combined CG was, the upper's attitude,
  ``V3 = (m1 V1 + m2 V2)/(m1 + m2)`` of the group CGs, body rates ``ω = I⁻¹ Rᵀ L`` from the
  total angular momentum about the combined CG (both spins ``R_i I_i ω_i`` and the orbital
  terms ``m_i r_i × v_i``) and the coupled body's full inertia; rotor speeds carried over. The
  plant integrates principal axes only, so `CoupledBody.integrator_params` refuses a tensor with
  products of inertia (none for the vertical linkage of vehicles with Ixx = Iyy). Failure: the
  faces bounce with the envelope's restitution along the upper's z_b (momentum conserving) and
  the magnets keep pulling; a later contact is a new attempt.
* **Wake.** A lower vehicle's rotors under an upper one get `wake.wake_thrust_factors`, from the
  upper rotors' current thrusts and the hub positions expressed in the lower's body frame,
  blended toward their mean as the upper's jets merge farther below (`wake.merge_wake_factors`);
  after coupling (active lower) from the coupled body's rotor geometry (`plant_wake`, which
  reads the plants into the model). Refreshed at ``wake_rate_hz``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from firmware_emu.coupling.body import (
    DEFAULT_ASSEMBLY,
    DEFAULT_LINKAGE_OFFSET_M,
    HORC_HEIGHT_M,
    CoupledBody,
    CouplingAssembly,
    couple_bodies,
)
from firmware_emu.coupling.capture import CaptureResult, RigidState, attempt_capture
from firmware_emu.coupling.stack_wake import StackWake
from firmware_emu.physics.dynamics import N_RIGID, Plant
from firmware_emu.physics.rotations import rot_z, rotation_zyx
from firmware_emu.physics.vehicles import VehicleParams


@dataclass(frozen=True)
class CouplingConfig:
    """Which two vehicles may couple, and how. Lengths [m], speeds [m/s]."""

    upper: str
    lower: str
    lower_active: bool = True  # False: the lower's motors are off once coupled (dead weight)
    offset_m: float = DEFAULT_LINKAGE_OFFSET_M  # CG-to-CG linkage distance when coupled
    assembly: CouplingAssembly = DEFAULT_ASSEMBLY
    vehicle_height_m: float = HORC_HEIGHT_M
    restitution: float = 0.5  # capture envelope's bounce model (estimate, see capture.py)
    hold_safety: float = 2.0  # magnets must hold this many lower weights
    # Faces meeting farther apart than this laterally do not touch (the magnets sit on 100 mm
    # plates, estimate); the vehicles' frames colliding is not modelled.
    contact_radius_m: float = 0.05
    magnet: bool = True  # apply the magnet pull before contact


@dataclass(frozen=True, eq=False)
class CaptureEvent:
    """One contact and what the envelope made of it."""

    t: float  # [s]
    upper: str
    lower: str
    result: CaptureResult
    upper_state: RigidState  # just before contact
    lower_state: RigidState


def rigid_state(y: np.ndarray) -> RigidState:
    R = rotation_zyx(float(y[6]), float(y[7]), float(y[8]))
    return RigidState.of(y[0:3], y[3:6], R, y[9:12])


def faces(cfg: CouplingConfig, yu: np.ndarray, yl: np.ndarray) -> tuple[np.ndarray, ...]:
    """Face centres, rotations and the face-to-face vector in the upper's frame.

    The matrix products as ``A.dot(x)``: the BLAS call ``A @ x`` makes, with less dispatch
    (a test pins it)."""
    Ru = rotation_zyx(*yu[6:9].tolist())
    Rl = rotation_zyx(*yl[6:9].tolist())
    h = 0.5 * cfg.offset_m
    fu = yu[0:3] + Ru.dot(np.array([0.0, 0.0, -h]))
    fl = yl[0:3] + Rl.dot(np.array([0.0, 0.0, h]))
    return fu, fl, Ru, Rl, Ru.T.dot(fl - fu)


@dataclass(frozen=True)
class Wrench:
    f_upper: np.ndarray  # inertial [N]
    m_upper: np.ndarray  # upper body frame [N·m]
    f_lower: np.ndarray
    m_lower: np.ndarray


ZERO_WRENCH = Wrench(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))


def magnet_wrench(cfg: CouplingConfig, yu: np.ndarray, yl: np.ndarray) -> Wrench:
    """Pull between the faces (zero beyond range or once the lower face is past the upper's)."""
    _, _, Ru, Rl, d_u = faces(cfg, yu, yl)
    dist = math.sqrt(d_u.dot(d_u))  # np.linalg.norm of a vector, without its dispatch
    if not cfg.magnet or d_u[2] > 0.0 or dist > cfg.assembly.range_m or dist < 1e-12:
        return ZERO_WRENCH
    # Direction: between point poles it would be d itself, which turns sideways as the gap
    # closes over a lateral miss (31 N of shear at contact for a 2 mm miss). Two discs face to
    # face pull mainly along their axes and centre with a shear ≈ F · miss / r_magnet, so the
    # direction used is (miss, gap + r_magnet), in the upper's frame.
    # Both forces act at the midpoint between the faces: action and reaction on one line, so
    # the pair's internal wrench has no net moment and keeps the angular momentum (applied at
    # each face, f and −f form a couple −d × f, since f is not along d).
    r_m = 0.5 * cfg.assembly.magnet_diameter_m
    n_u = np.array([d_u[0], d_u[1], d_u[2] - r_m])
    f = cfg.assembly.magnet_force(dist) * Ru.dot(n_u / math.sqrt(n_u.dot(n_u)))
    h = 0.5 * cfg.offset_m
    arm_u = np.array([0.0, 0.0, -h]) + 0.5 * d_u  # midpoint from the upper's CG, upper frame
    arm_l = Rl.T.dot(Ru.dot(arm_u) + yu[0:3] - yl[0:3])
    m_u = np.cross(arm_u, Ru.T.dot(f))
    m_l = np.cross(arm_l, Rl.T.dot(-f))
    return Wrench(f, m_u, -f, m_l)


def face_gap(cfg: CouplingConfig, yu: np.ndarray, yl: np.ndarray) -> tuple[float, float]:
    """(gap along the upper's z_b, lateral miss) between the faces [m]."""
    d_u = faces(cfg, yu, yl)[4]
    return float(-d_u[2]), float(math.hypot(d_u[0], d_u[1]))


# a member's yaw rotation, its transpose (a view), CG offset (array, floats), rotor indices
_MemberConsts = tuple[
    np.ndarray, np.ndarray, np.ndarray, tuple[float, float, float], tuple[int, ...]
]


@dataclass
class CoupledPair:
    """Two vehicles as one plant; members see it through `Member` views."""

    config: CouplingConfig
    body: CoupledBody
    plant: Plant
    t_coupled: float
    state0: np.ndarray  # the coupled state the capture started (CG, V3, upper's attitude)
    _cache_t: float = field(default=math.nan, repr=False)
    _cache: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    _member_consts: dict[str, _MemberConsts] = field(default_factory=dict, repr=False)
    _pulse_order: tuple[tuple[int, int], ...] | None = field(default=None, repr=False)
    _wake: StackWake | None = field(default=None, repr=False)

    def member_state(self, name: str) -> np.ndarray:
        """The coupled state seen as one member's own 12 + 4 state (its CG, axes, rotors).

        One array per member and plant time (every reader of an LL step shares it); the plant
        replaces its state when it steps. Member.position / velocity / attitude / rates,
        inlined: the matrix products as ``A.dot(x)`` (the BLAS call ``A @ x`` makes, with less
        dispatch), the element sums and products on the same values as Python floats, the
        angles as `euler_zyx` takes them (the same IEEE operations; a test pins it against the
        array expression)."""
        if self._cache_t != self.plant.t:
            self._cache.clear()
            self._cache_t = self.plant.t
        hit = self._cache.get(name)
        if hit is not None:
            return hit
        consts = self._member_consts.get(name)
        if consts is None:
            consts = self._member_consts[name] = self._consts(name)
        Rz, RzT, r_arr, (rx, ry, rz), rotor_idx = consts
        y = self.plant.state
        s = y.tolist()
        R = rotation_zyx(s[6], s[7], s[8])
        w0, w1, w2 = s[9], s[10], s[11]
        wxr = np.array((w1 * rz - w2 * ry, w2 * rx - w0 * rz, w0 * ry - w1 * rx))
        p0, p1, p2 = R.dot(r_arr).tolist()
        v0, v1, v2 = R.dot(wxr).tolist()
        (m00, _, _), (m10, _, _), (m20, m21, m22) = R.dot(Rz).tolist()  # euler_zyx of it
        theta = -math.asin(max(-1.0, min(1.0, m20)))
        phi, psi = math.atan2(m21, m22), math.atan2(m10, m00)
        q0, q1, q2 = RzT.dot(y[9:12]).tolist()
        rotors = [s[i] for i in rotor_idx] if rotor_idx else [0.0] * 4  # passive: motors off
        pos_vel = (s[0] + p0, s[1] + p1, s[2] + p2, s[3] + v0, s[4] + v1, s[5] + v2)
        out = np.array([*pos_vel, phi, theta, psi, q0, q1, q2, *rotors])
        self._cache[name] = out
        return out

    def _consts(self, name: str) -> _MemberConsts:
        """Per member, fixed at the capture: its yaw rotation (and the view of its transpose),
        CG offset (array and floats) and its rotors' state indices."""
        m = self.body.upper if name == self.config.upper else self.body.lower
        Rz = rot_z(m.yaw_rad)
        idx = tuple(N_RIGID + i for i in m.rotor_indices)
        return (Rz, Rz.T, np.asarray(m.cg_offset_m), m.cg_offset_m, idx)

    def pulses(self, upper: Sequence[float], lower: Sequence[float]) -> list[float]:
        """The coupled plant's inputs, in `CoupledBody.rotor_owner` order (each owner's pulses
        in their order)."""
        order = self._pulse_order
        if order is None:
            seen = [0, 0]
            picks = []
            for o in self.body.rotor_owner:
                src = 0 if o == "upper" else 1
                picks.append((src, seen[src]))
                seen[src] += 1
            order = self._pulse_order = tuple(picks)
        by = (upper, lower)
        return [by[src][k] for src, k in order]

    def wake(self) -> StackWake:
        """The stack's wake model (its rotor geometry is fixed in the coupled frame)."""
        if self._wake is None:
            b = self.body
            rot = b.params.rotors
            self._wake = StackWake(
                [rot[i].position_m for i in b.upper.rotor_indices],
                [rot[i].position_m for i in b.lower.rotor_indices],
                b.params.k_thrust,
            )
        return self._wake


def check_coupling_inertia(cfg: CouplingConfig, upper: VehicleParams, lower: VehicleParams) -> None:
    """Fail fast, before flight, if some capture of this pair would build a coupled inertia
    the diagonal-only plant cannot take (`CoupledBody.integrator_params` raises at capture).

    Captures seat the lower on the upper's axis at whatever relative yaw they meet; the product
    of inertia ``(Ixx − Iyy) sin ψ cos ψ`` of the lower's rotated tensor is largest at 45°, the
    other terms do not depend on ψ, so checking 0° and 45° covers every yaw. Raises
    `CouplingError`.
    """
    for psi in (0.0, math.pi / 4):
        couple_bodies(
            upper,
            lower,
            cfg.offset_m,
            psi,
            cfg.lower_active,
            cfg.assembly,
            vehicle_height_m=cfg.vehicle_height_m,
        ).integrator_params()


def couple(
    cfg: CouplingConfig,
    res: CaptureResult,
    yu: np.ndarray,
    yl: np.ndarray,
    t: float,
    plant_dt: float,
    ground_z: float | None,
) -> CoupledPair:
    """The coupled plant a successful capture starts (see the module docstring)."""
    body = res.coupled
    assert body is not None and res.position_m is not None and res.v3_m_s is not None
    assert res.rates_rad_s is not None
    params = body.integrator_params()  # refuses products of inertia the plant would drop
    n = params.n_rotors
    y0 = np.zeros(N_RIGID + n)
    y0[0:3] = res.position_m
    y0[3:6] = res.v3_m_s
    y0[6:9] = yu[6:9]  # the coupled axes are the upper's
    y0[9:12] = res.rates_rad_s  # from the total angular momentum (capture.attempt_capture)
    y0[N_RIGID : N_RIGID + 4] = yu[N_RIGID : N_RIGID + 4]
    if n > 4:
        y0[N_RIGID + 4 :] = yl[N_RIGID : N_RIGID + 4]
    # The stack stands on the lower vehicle: its CG may not go below the ground.
    gz = None if ground_z is None else ground_z - body.lower.cg_offset_m[2]
    plant = Plant(params, y0, dt=plant_dt, ground_z=gz)
    plant.t = t
    return CoupledPair(cfg, body, plant, t, y0.copy())


def bounce(cfg: CouplingConfig, pu: Plant, pl: Plant, gap: float) -> None:
    """Failed contact: restitution impulse along the upper's z_b; faces put back to touching."""
    zu = rotation_zyx(*(float(a) for a in pu.state[6:9]))[:, 2]
    mu, ml = pu.params.mass_kg, pl.params.mass_kg
    v_n = float((pl.state[3:6] - pu.state[3:6]) @ zu)  # > 0: the lower closing upward
    if v_n > 0.0:
        j = (1.0 + cfg.restitution) * mu * ml / (mu + ml) * v_n
        pu.state[3:6] += j / mu * zu
        pl.state[3:6] -= j / ml * zu
    if gap < 0.0:
        pl.state[0:3] += gap * zu


def load_solvers() -> None:
    """Import the contact and capture solvers now: scipy's ``solve_ivp`` (impact.py) and
    ``brentq`` (capture.py), which `attempt` otherwise imports at the first contact (~0.3-0.4 s,
    kept lazy for lockstep runs that never touch). A real-time loop calls this before its clock
    starts: at 200 Hz that import was a stall at the moment of docking, which the ground station
    saw as lost motion capture and telemetry."""
    import importlib

    for module in ("scipy.integrate", "scipy.optimize"):
        importlib.import_module(module)


def attempt(
    cfg: CouplingConfig,
    upper: VehicleParams,
    lower: VehicleParams,
    yu: np.ndarray,
    yl: np.ndarray,
    gap: float,
    t: float,
) -> CaptureEvent:
    """Judge a contact; the lower is moved back to zero gap first (penetration ≤ v·dt)."""
    su = rigid_state(yu)
    sl0 = rigid_state(yl)
    shift = (gap - 1e-9) * su.attitude[:, 2]  # to just touching (1 nm gap)
    sl = RigidState.of(sl0.position_m + shift, sl0.velocity_m_s, sl0.attitude, sl0.rates_rad_s)
    res = attempt_capture(
        upper,
        lower,
        su,
        sl,
        offset_m=cfg.offset_m,
        assembly=cfg.assembly,
        lower_active=cfg.lower_active,
        vehicle_height_m=cfg.vehicle_height_m,
        restitution=cfg.restitution,
        hold_safety=cfg.hold_safety,
    )
    return CaptureEvent(t, cfg.upper, cfg.lower, res, su, sl0)
