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
  after coupling (active lower) from the coupled body's rotor geometry. Refreshed at
  ``wake_rate_hz``.
"""

from __future__ import annotations

import math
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
from firmware_emu.coupling.wake import merge_wake_factors, wake_thrust_factors
from firmware_emu.physics.dynamics import N_RIGID, Plant
from firmware_emu.physics.rotations import euler_zyx, rot_z, rotation_zyx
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
    """Face centres, rotations and the face-to-face vector in the upper's frame."""
    Ru = rotation_zyx(float(yu[6]), float(yu[7]), float(yu[8]))
    Rl = rotation_zyx(float(yl[6]), float(yl[7]), float(yl[8]))
    h = 0.5 * cfg.offset_m
    fu = yu[0:3] + Ru @ np.array([0.0, 0.0, -h])
    fl = yl[0:3] + Rl @ np.array([0.0, 0.0, h])
    return fu, fl, Ru, Rl, Ru.T @ (fl - fu)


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
    dist = float(np.linalg.norm(d_u))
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
    f = cfg.assembly.magnet_force(dist) * (Ru @ (n_u / float(np.linalg.norm(n_u))))
    h = 0.5 * cfg.offset_m
    arm_u = np.array([0.0, 0.0, -h]) + 0.5 * d_u  # midpoint from the upper's CG, upper frame
    arm_l = Rl.T @ (Ru @ (np.array([0.0, 0.0, -h]) + 0.5 * d_u) + yu[0:3] - yl[0:3])
    m_u = np.cross(arm_u, Ru.T @ f)
    m_l = np.cross(arm_l, Rl.T @ -f)
    return Wrench(f, m_u, -f, m_l)


def face_gap(cfg: CouplingConfig, yu: np.ndarray, yl: np.ndarray) -> tuple[float, float]:
    """(gap along the upper's z_b, lateral miss) between the faces [m]."""
    d_u = faces(cfg, yu, yl)[4]
    return float(-d_u[2]), float(math.hypot(d_u[0], d_u[1]))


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
    _member_consts: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = field(
        default_factory=dict, repr=False
    )

    def member_state(self, name: str) -> np.ndarray:
        """The coupled state seen as one member's own 12 + 4 state (its CG, axes, rotors)."""
        if self._cache_t != self.plant.t:
            self._cache.clear()
            self._cache_t = self.plant.t
        hit = self._cache.get(name)
        if hit is not None:
            return hit
        m = self.body.upper if name == self.config.upper else self.body.lower
        consts = self._member_consts.get(name)
        if consts is None:  # per member, fixed at the capture: its yaw rotation, CG, rotors
            idx = N_RIGID + np.asarray(m.rotor_indices, dtype=np.intp)
            consts = self._member_consts[name] = (rot_z(m.yaw_rad), np.asarray(m.cg_offset_m), idx)
        Rz, r_arr, rotor_idx = consts
        y = self.plant.state
        R = rotation_zyx(float(y[6]), float(y[7]), float(y[8]))
        w = y[9:12]
        r = m.cg_offset_m
        # Member.position / velocity / attitude / rates, inlined (called every LL step)
        wxr = np.array(
            [w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2], w[0] * r[1] - w[1] * r[0]]
        )
        out = np.zeros(N_RIGID + 4)
        out[0:3] = y[0:3] + R @ r_arr
        out[3:6] = y[3:6] + R @ wxr
        out[6:9] = euler_zyx(R @ Rz)
        out[9:12] = Rz.T @ w
        if m.rotor_indices:
            out[N_RIGID:] = y[rotor_idx]
        self._cache[name] = out
        return out

    def pulses(self, upper: tuple[float, ...], lower: tuple[float, ...]) -> list[float]:
        """The coupled plant's inputs, in `CoupledBody.rotor_owner` order."""
        by = {"upper": list(upper), "lower": list(lower)}
        return [by[o].pop(0) for o in self.body.rotor_owner]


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


def _hubs(y: np.ndarray, params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    R = rotation_zyx(float(y[6]), float(y[7]), float(y[8]))
    hubs = np.array([r.position_m for r in params.rotors])
    return y[0:3] + hubs @ R.T, R


def pair_wake_factors(upper: Plant, lower: Plant, reach_m: float = 1.0) -> tuple[float, ...] | None:
    """Thrust factors of ``lower``'s rotors in ``upper``'s wake; None if clear of it."""
    yu, yl = upper.state, lower.state
    dz = float(yu[2] - yl[2])
    if dz <= 0.0 or math.hypot(*(yu[0:2] - yl[0:2])) > reach_m:
        return None
    hu, _ = _hubs(yu, upper.params)
    hl, Rl = _hubs(yl, lower.params)
    kt = upper.params.k_thrust
    wu = yu[N_RIGID:]
    wl = yl[N_RIGID:]
    thrust_u = [float(e * kt * w * w) for e, w in zip(upper.thrust_factor, wu, strict=True)]
    clean_l = [float(lower.params.k_thrust * w * w) for w in wl]
    up_l = (hu - yl[0:3]) @ Rl  # hubs in the lower's body frame
    lo_l = (hl - yl[0:3]) @ Rl
    f = wake_thrust_factors(
        [tuple(p) for p in up_l], thrust_u, [tuple(p) for p in lo_l], clean_l, kt
    )
    return merge_wake_factors(f, float(np.mean(up_l[:, 2]) - np.mean(lo_l[:, 2])))


def coupled_wake_factors(pair: CoupledPair) -> np.ndarray:
    """Thrust factors of every rotor of a coupled stack (the lower's in the upper's wake)."""
    b, y = pair.body, pair.plant.state
    out = np.ones(b.params.n_rotors)
    lo = list(b.lower.rotor_indices)
    if not lo:
        return out
    up = list(b.upper.rotor_indices)
    rot = b.params.rotors
    kt = b.params.k_thrust
    w = y[N_RIGID:]
    out[lo] = wake_thrust_factors(
        [rot[i].position_m for i in up],
        [float(kt * w[i] ** 2) for i in up],
        [rot[i].position_m for i in lo],
        [float(kt * w[i] ** 2) for i in lo],
        kt,
    )
    return out
