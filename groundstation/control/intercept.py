"""Interception (thesis 3.3.2, eq. 3.25) and the docking approach that ends it in a capture.

Law (3.25): ``a_des = K_P^int Δpos + K_D^int Δvel`` with ``Δpos = p_aim − p_chaser`` and
``Δvel = v_aim − v_chaser``, on the relative state from motion capture. The aim point is the
target's magnet offset by the linkage distance: the chaser's CG ``linkage_offset_m`` above the
target's CG (coupled geometry; both level), plus a docking height ``h`` that the `Docking`
phase machine lowers to zero. The chaser matches the target's yaw (plus ``yaw_offset_rad``).

Docking (not spelled out in the thesis, whose chaser meets the target's magnet directly): the
capture envelope is tight (15 mm lateral miss, `firmware_emu.coupling.capture`), so the chaser first
holds ``approach_height_m`` above the contact height until the relative error has stayed under
``align_tol_m`` for ``align_hold_s``, then descends, at ``h / descent_time_s`` (at most
``descent_speed_max_m_s``) high up and ``descent_speed_m_s`` near contact (well under the 1.1 m/s
bounce limit; the magnets' own pull adds ≈ 0.64 m/s at contact), to ``press_m`` below contact;
it climbs back if the lateral error exceeds ``abort_tol_m``.

Why so high (0.8 m): the chaser's wake on the target. Coaxial and within 4 cm laterally the
wake takes thrust off all four of the target's rotors alike (the downwash feed-forward makes it
up), but passing over the target at 0.1–0.35 m lateral offset it covers some rotors and not
others, a torque the target's attitude loop answers slowly (tens of degrees of tilt when passed
over 0.4 m above). 0.8 m higher up the chaser's four slipstreams have merged into one column
(`firmware_emu.coupling.wake.merge_wake_factors`) that loads the target's rotors alike.
Pure: time is an argument.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from groundstation.control.pd import ArrayLike3, PDGains, as_vec3, pd_acceleration


@dataclass(frozen=True)
class InterceptParams:
    linkage_offset_m: float = 0.15  # chaser CG above the target CG when coupled [m]
    approach_height_m: float = 0.8  # docking height above contact while aligning [m]
    descent_speed_m_s: float = 0.15  # docking descent rate near contact [m/s]
    descent_time_s: float = 1.5  # higher up the descent rate is h / this ... [s]
    descent_speed_max_m_s: float = 0.6  # ... up to this [m/s]
    press_m: float = 0.02  # the descent reference ends this far below contact [m]
    # Descent gate: the descent itself takes ≈ 3 s more to align, and within the last few
    # centimetres the magnets pull the faces concentric (misses at contact are < 2 mm).
    align_tol_m: float = 0.02  # horizontal error to start the descent [m] ...
    align_z_tol_m: float = 0.06  # ... with the vertical error below this [m]
    align_hold_s: float = 0.4  # ... held for this long [s]
    abort_tol_m: float = 0.05  # lateral error that aborts the descent [m] ...
    abort_below_m: float = 0.1  # ... unless the docking height is already below this [m]
    yaw_offset_rad: float = 0.0  # chaser yaw = target yaw + this (thesis: matching, 0)
    # Drag feed-forward: a_ff = this × the aim velocity [1/s]. Linear drag D/m of the flying
    # vehicle (HORC quad with assembly: 0.1 kg/s / 0.57 kg); without it a PD chasing a target at
    # 0.4 m/s lags by D v/(m Kp), 18 mm with the docking gains, more than the capture envelope.
    drag_ff_per_s: float = 0.175
    aim_lateral_m: tuple[float, float] = (0.0, 0.0)  # deliberate aim error (tests, sweeps) [m]


def intercept_acceleration(
    gains: PDGains,
    chaser_pos: ArrayLike3,
    chaser_vel: ArrayLike3,
    target_pos: ArrayLike3,
    target_vel: ArrayLike3,
    aim_offset: ArrayLike3,
    aim_vel: ArrayLike3 | float = 0.0,
) -> np.ndarray:
    """Eq. 3.25 [m/s²]: PD on target + aim_offset − chaser and target vel + aim_vel − chaser vel."""
    tp = as_vec3(target_pos, "target_pos")
    tv = as_vec3(target_vel, "target_vel")
    return pd_acceleration(
        gains, chaser_pos, chaser_vel, tp + as_vec3(aim_offset), tv + as_vec3(aim_vel)
    )


class Phase(enum.Enum):
    APPROACH = "approach"  # hold the docking height above contact, align
    DESCEND = "descend"  # lower the docking height to contact


class Docking:
    """Docking height h(t) over the contact geometry, and its phase; every switch is an event."""

    def __init__(self, params: InterceptParams, t: float) -> None:
        self.params = params
        self.phase = Phase.APPROACH
        self.h = params.approach_height_m
        self._t = t
        self._t_ok: float | None = None

    def aim(
        self, t: float, error_m: float, lateral_m: float
    ) -> tuple[np.ndarray, float, list[str]]:
        """Aim offset from the target CG [m], its rate [m/s] along z, and switch messages.

        ``error_m``/``lateral_m``: the chaser's current 3-D / horizontal distance from its aim.
        """
        p = self.params
        vertical_m = math.sqrt(max(error_m * error_m - lateral_m * lateral_m, 0.0))
        dt = max(t - self._t, 0.0)
        self._t = t
        events: list[str] = []
        if self.phase is Phase.APPROACH:
            if lateral_m < p.align_tol_m and vertical_m < p.align_z_tol_m:
                self._t_ok = t if self._t_ok is None else self._t_ok
            else:
                self._t_ok = None
            if self._t_ok is not None and t - self._t_ok >= p.align_hold_s - 1e-9:
                self.phase = Phase.DESCEND
                events.append(f"docking: aligned within {1e3 * p.align_tol_m:.0f} mm, descending")
        elif lateral_m > p.abort_tol_m and self.h > p.abort_below_m:
            self.phase = Phase.APPROACH
            self._t_ok = None
            events.append(
                f"docking: lateral error {1e3 * lateral_m:.0f} mm > {1e3 * p.abort_tol_m:.0f} mm,"
                " climbing back"
            )
        rate = 0.0
        if self.phase is Phase.DESCEND and self.h > -p.press_m:
            fast = min(p.descent_speed_max_m_s, max(self.h, 0.0) / p.descent_time_s)
            rate = -max(p.descent_speed_m_s, fast)
        elif self.phase is Phase.APPROACH and self.h < p.approach_height_m:
            rate = p.descent_speed_m_s
        lo, hi = -p.press_m, p.approach_height_m
        self.h = min(max(self.h + rate * dt, lo), hi)
        if self.h in (lo, hi):
            rate = 0.0
        ax, ay = p.aim_lateral_m
        return np.array([ax, ay, p.linkage_offset_m + self.h]), rate, events

    def reference(
        self,
        t: float,
        chaser_pos: ArrayLike3,
        target_pos: ArrayLike3,
        target_vel: ArrayLike3,
        target_yaw: float,
    ) -> tuple[np.ndarray, np.ndarray, float, list[str]]:
        """The chaser's set point for (3.25) from the target's track: (position [m], velocity
        [m/s], yaw [rad], switch messages). Position: target + aim offset; velocity: target's
        plus the docking rate; yaw: the target's plus ``yaw_offset_rad``."""
        p = self.params
        tp, tv = as_vec3(target_pos, "target_pos"), as_vec3(target_vel, "target_vel")
        aim_now = tp + np.array([*p.aim_lateral_m, p.linkage_offset_m + self.h])
        err = aim_now - as_vec3(chaser_pos, "chaser_pos")
        offset, rate, events = self.aim(
            t, float(np.linalg.norm(err)), float(np.hypot(err[0], err[1]))
        )
        return tp + offset, tv + np.array([0.0, 0.0, rate]), target_yaw + p.yaw_offset_rad, events
