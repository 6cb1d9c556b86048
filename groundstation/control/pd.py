"""Position PD law of the high-level controller (THESIS-NOTES §4, eq. 4.1).

`a_des = Kp (p_sp − p) + Kd (v_sp − v) + a_ff`, with diagonal gains per inertial axis
(x, y, z; z up). The same law with the target's state as set point is the interception law
(3.25): pass `pos_sp = target_pos + offset` and `vel_sp = target_vel`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from groundstation.control.errors import ControlError

Vec3 = tuple[float, float, float]
ArrayLike3 = Sequence[float] | npt.NDArray[np.floating]

# Numerical guard only: errors and feed-forward are clamped to this magnitude before the gains
# are applied, so that huge-but-finite inputs can never overflow to inf or produce inf − inf = NaN.
# It is ~10⁶ m (or m/s, m/s²), far outside anything physical, so it never changes a real command.
NUMERIC_GUARD = 1.0e6
MAX_GAIN = 1.0e6  # upper bound on any gain, same reason (and no physical loop is near it)


def as_vec3(value: ArrayLike3 | float, name: str = "value") -> npt.NDArray[np.float64]:
    """Return `value` as a finite float64 array of shape (3,); a scalar 0 broadcasts.

    Raises ControlError if the shape is wrong or any entry is NaN/inf: a NaN pose must not
    silently become a command.
    """
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ControlError(f"{name} must have 3 components (x, y, z), got shape {arr.shape}")
    if not np.isfinite(arr).all():  # the method: a third of np.all's cost (a 20 Hz hot path)
        raise ControlError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def floats3(value: ArrayLike3 | float, name: str = "value") -> Vec3:
    """`as_vec3` as three Python floats: the same values, checks and errors, without an array
    for the inputs of the 20 Hz loop (a float64 vector, a 3-sequence or a scalar)."""
    if type(value) is np.ndarray and value.shape == (3,) and value.dtype == np.float64:
        x, y, z = value.tolist()
    elif type(value) in (tuple, list) and len(value) == 3:  # type: ignore[arg-type]
        try:
            x, y, z = (float(v) for v in value)  # type: ignore[union-attr]
        except (TypeError, ValueError, OverflowError):  # as_vec3 says what is wrong
            x, y, z = as_vec3(value, name).tolist()
    elif type(value) is float or type(value) is int:
        x = y = z = float(value)
    else:
        x, y, z = as_vec3(value, name).tolist()
        return (x, y, z)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ControlError(f"{name} must be finite, got {[x, y, z]}")
    return (x, y, z)


def _guard1(x: float) -> float:
    """`_guard` of one component (Python floats do not trap on overflow: ``sp − measured`` may
    be ±inf here too, and is clipped the same way)."""
    return -NUMERIC_GUARD if x < -NUMERIC_GUARD else (NUMERIC_GUARD if x > NUMERIC_GUARD else x)


def _guard(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``np.clip(x, -NUMERIC_GUARD, NUMERIC_GUARD)``, the same values (the bounds are not 0, so
    no signed-zero tie), as two ufunc calls: np.clip's dispatch costs ~5x more."""
    return np.minimum(np.maximum(x, -NUMERIC_GUARD), NUMERIC_GUARD)


def _gain_triple(value: Sequence[float], name: str) -> Vec3:
    vals = tuple(float(v) for v in value)
    if len(vals) != 3:
        raise ControlError(f"{name} needs one gain per axis (x, y, z), got {len(vals)}")
    if not all(0.0 <= v <= MAX_GAIN for v in vals):
        raise ControlError(f"{name} gains must be in [0, {MAX_GAIN:g}], got {vals}")
    return (vals[0], vals[1], vals[2])


@dataclass(frozen=True)
class PDGains:
    """Diagonal PD gains per inertial axis (x, y, z)."""

    kp: Vec3  # proportional gain on position error [1/s² = (m/s²)/m]
    kd: Vec3  # derivative gain on velocity error [1/s = (m/s²)/(m/s)]

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", _gain_triple(self.kp, "kp"))
        object.__setattr__(self, "kd", _gain_triple(self.kd, "kd"))

    @classmethod
    def uniform(cls, kp: float, kd: float) -> PDGains:
        """Same gains on all three axes."""
        return cls(kp=(kp, kp, kp), kd=(kd, kd, kd))

    @classmethod
    def from_natural_frequency(cls, omega_n: Vec3, zeta: Vec3 = (1.0, 1.0, 1.0)) -> PDGains:
        """Gains giving the double integrator `ë = −kd ė − kp e` natural frequency `omega_n`
        [rad/s] and damping ratio `zeta` [-] per axis: `kp = ωn²`, `kd = 2 ζ ωn`
        (ζ = 1 is critically damped, as the thesis's joint controller in z)."""
        kp = tuple(w * w for w in omega_n)
        kd = tuple(2.0 * z * w for z, w in zip(zeta, omega_n, strict=True))
        return cls(kp=(kp[0], kp[1], kp[2]), kd=(kd[0], kd[1], kd[2]))


def pd_acceleration(
    gains: PDGains,
    pos: ArrayLike3,
    vel: ArrayLike3,
    pos_sp: ArrayLike3,
    vel_sp: ArrayLike3 | float = 0.0,
    acc_ff: ArrayLike3 | float = 0.0,
) -> npt.NDArray[np.float64]:
    """Desired inertial acceleration [m/s²] (eq. 4.1), e = set point − measured.

    Inputs are inertial (z up) in SI: positions [m], velocities [m/s], feed-forward [m/s²].
    """
    return np.array(pd_acceleration3(gains, pos, vel, pos_sp, vel_sp, acc_ff))


def pd_acceleration3(
    gains: PDGains,
    pos: ArrayLike3,
    vel: ArrayLike3,
    pos_sp: ArrayLike3,
    vel_sp: ArrayLike3 | float = 0.0,
    acc_ff: ArrayLike3 | float = 0.0,
) -> Vec3:
    """`pd_acceleration` as three floats, computed per axis with the operations of the array
    expression ``kp * guard(pos_sp − pos) + kd * guard(vel_sp − vel) + guard(acc_ff)``."""
    p = floats3(pos, "pos")
    v = floats3(vel, "vel")
    p_sp = floats3(pos_sp, "pos_sp")
    v_sp = floats3(vel_sp, "vel_sp")
    ff = floats3(acc_ff, "acc_ff")
    kp, kd = gains.kp, gains.kd
    a = [
        kp[i] * _guard1(p_sp[i] - p[i]) + kd[i] * _guard1(v_sp[i] - v[i]) + _guard1(ff[i])
        for i in range(3)
    ]
    return (a[0], a[1], a[2])
