"""The joint controller of a coupled stack, and coupling detection from motion capture.

After capture the two vehicles are one rigid body of mass ``m_T`` (thesis 2.7, 3.3.1). The joint
controller is the position PD of 4.1 on the *upper* vehicle's position (set points are the
upper's, as in the thesis), with the stack's mass in the inversion and a thrust map tuned for
the coupled hover, gains from the joint `GainSchedule`.

Thrust split (decision): with an active lower the ground station sends BOTH autopilots the same
collective pulse, the one at which the stack's 8 rotors together give the demanded total thrust.
Each autopilot mixes it into its 4 motors with its own attitude loop. ``thrust_map`` therefore
maps the stack's total thrust to that common pulse: it is `ThrustMap.tuned_for_hover` at the
pulse that hovers the stack, which the emulator computes with the lower's rotors in the upper's
wake (on real vehicles: the measured coupled hover pulse). Equal pulses, rather than thrusts
split by a modelled wake factor, keep the two autopilots symmetric and need no knowledge of the
wake beyond the hover pulse. With a passive lower only the upper is commanded; its map carries
the stack on 4 rotors.

Attitude: one desired acceleration, inverted at each member's own measured yaw, so each
autopilot receives roll and pitch in its own axes; the lower's yaw set point is its measured yaw
plus the upper's yaw error, so both yaw loops chase the same error and never fight.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from groundstation.control.frames import wrap_angle
from groundstation.control.highlevel import HighLevelController, HLOutput, HLParams
from groundstation.control.limits import Limits
from groundstation.control.pd import ArrayLike3, PDGains
from groundstation.control.thrust_map import ThrustMap


@dataclass(frozen=True)
class JointParams:
    mass_kg: float  # m_T, both vehicles and both assemblies [kg]
    thrust_map: ThrustMap  # stack's total thrust ↔ the common collective pulse
    lower_active: bool = True
    linkage_offset_m: float = 0.15  # upper CG above lower CG [m]
    limits: Limits = field(default_factory=Limits)


@dataclass(frozen=True)
class JointOutput:
    upper: HLOutput
    lower: HLOutput | None  # None when the lower is passive


def joint_outputs(
    params: JointParams,
    gains: PDGains,
    pos: ArrayLike3,
    vel: ArrayLike3,
    yaw_upper: float,
    yaw_lower: float,
    pos_sp: ArrayLike3,
    vel_sp: ArrayLike3 | float = 0.0,
    yaw_sp: float = 0.0,
    acc_ff: ArrayLike3 | float = 0.0,
) -> JointOutput:
    """One tick of the joint controller on the upper's position [m], velocity [m/s], yaws [rad]."""
    ctl = HighLevelController(
        HLParams(gains, params.mass_kg, params.thrust_map, params.limits, tilt_compensation=False)
    )
    up = ctl.compute(pos, vel, yaw_upper, pos_sp, vel_sp, yaw_sp, acc_ff)
    if not params.lower_active:
        return JointOutput(up, None)
    yaw_sp_lower = wrap_angle(yaw_lower + wrap_angle(yaw_sp - yaw_upper))
    lo = ctl.compute(pos, vel, yaw_lower, pos_sp, vel_sp, yaw_sp_lower, acc_ff)
    return JointOutput(up, lo)


def brake_setpoint(
    pos: ArrayLike3, vel: ArrayLike3, gains: PDGains, max_ahead_m: float
) -> np.ndarray:
    """Horizontal set point at which the PD asks for zero acceleration, ``p + v · kd/kp``.

    For a stack caught moving: the PD then brakes it smoothly rather than pulling it back to
    where it was caught. Vertically it holds the height (a descending stack must not sink on);
    the offset is capped at ``max_ahead_m`` (the velocity estimate just after impact is inflated).
    """
    p, v = np.asarray(pos, dtype=float), np.asarray(vel, dtype=float)
    kp, kd = np.asarray(gains.kp), np.asarray(gains.kd)
    ratio = np.divide(kd, kp, out=np.zeros(3), where=kp > 0.0)
    ratio[2] = 0.0
    ahead = v * ratio
    n = float(np.linalg.norm(ahead))
    if n > max_ahead_m:
        ahead *= max_ahead_m / n
    return p + ahead


@dataclass(frozen=True)
class DetectorParams:
    """Coupled geometry seen by motion capture: the CGs ``offset`` apart, upper on top.

    Rigidly coupled, the CG distance is the linkage offset whatever the stack's tilt (the
    horizontal part is ``offset · sin(tilt)``, 26 mm at 10°), and the two move as one.
    """

    dist_tol_m: float = 0.008  # | |Δp| − offset | [m]: 5 mm more and the faces are apart
    # horizontal distance [m]: offset · sin 13°; a chaser pressed down beside the target (no
    # contact beyond the 50 mm plates, frames not modelled) must not look coupled
    lateral_tol_m: float = 0.035
    speed_tol_m_s: float = 0.15  # relative speed (mocap velocity noise ≈ 0.03 m/s) [m/s]
    ticks: int = 2  # consecutive HL ticks


class CouplingDetector:
    """The ground station's only evidence of a capture: the two bodies move as one."""

    def __init__(self, offset_m: float, params: DetectorParams | None = None) -> None:
        self.offset_m = offset_m
        self.params = params or DetectorParams()
        self.count = 0

    def update(self, rel_pos: ArrayLike3, rel_vel: ArrayLike3) -> bool:
        """``rel_*`` = upper − lower; True once the coupled geometry held for ``ticks`` ticks."""
        p = self.params
        d = np.asarray(rel_pos, dtype=float)
        v = np.asarray(rel_vel, dtype=float)
        ok = (
            float(d[2]) > 0.0
            and abs(float(np.linalg.norm(d)) - self.offset_m) < p.dist_tol_m
            and float(np.hypot(d[0], d[1])) < p.lateral_tol_m
            and float(np.linalg.norm(v)) < p.speed_tol_m_s
        )
        self.count = self.count + 1 if ok else 0
        return self.count >= p.ticks
