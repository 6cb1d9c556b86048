"""The wake between the world's plants: thrust factors of a lower vehicle's rotors in an upper
one's slipstream (two free vehicles), and of a coupled stack's lower rotors (its `StackWake`).

`firmware_emu.coupling.wake` is the model; this reads the plants' states into it. Pure.
"""

from __future__ import annotations

import math

import numpy as np

from firmware_emu.coupling.mechanics import CoupledPair
from firmware_emu.coupling.wake import merge_wake_factors, wake_thrust_factors
from firmware_emu.physics.dynamics import N_RIGID, Plant
from firmware_emu.physics.rotations import rotation_zyx
from firmware_emu.physics.vehicles import VehicleParams

_HUB_ARRAYS: dict[int, tuple[VehicleParams, np.ndarray]] = {}  # by id(params), params kept


def _hub_array(params: VehicleParams) -> np.ndarray:
    """The rotor hubs of ``params`` as an n × 3 array (built once a params object)."""
    hit = _HUB_ARRAYS.get(id(params))
    if hit is None or hit[0] is not params:
        if len(_HUB_ARRAYS) >= 64:
            _HUB_ARRAYS.clear()
        hit = _HUB_ARRAYS[id(params)] = (params, np.array([r.position_m for r in params.rotors]))
    return hit[1]


def _hubs(y: np.ndarray, s: list[float], params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Inertial rotor hubs and the body rotation of state ``y`` (``s``: it as floats)."""
    R = rotation_zyx(s[6], s[7], s[8])
    return y[0:3] + _hub_array(params).dot(R.T), R


def pair_wake_factors(upper: Plant, lower: Plant, reach_m: float = 1.0) -> tuple[float, ...] | None:
    """Thrust factors of ``lower``'s rotors in ``upper``'s wake; None if clear of it.

    Scalars in Python floats (the same IEEE operations as on numpy's float64 scalars and
    elements, cheaper); the matrix products as ``A.dot(B)`` (the BLAS call of ``A @ B``), the
    means on the arrays, as they were (a test pins it against the array expression)."""
    yu, yl = upper.state, lower.state
    su, sl = yu.tolist(), yl.tolist()
    dz = su[2] - sl[2]
    if dz <= 0.0 or math.hypot(su[0] - sl[0], su[1] - sl[1]) > reach_m:
        return None
    hu, _ = _hubs(yu, su, upper.params)
    hl, Rl = _hubs(yl, sl, lower.params)
    kt = upper.params.k_thrust
    thrust_u = [
        e * kt * w * w for e, w in zip(upper.thrust_factor.tolist(), su[N_RIGID:], strict=True)
    ]
    kt_l = lower.params.k_thrust
    clean_l = [kt_l * w * w for w in sl[N_RIGID:]]
    up_l = (hu - yl[0:3]).dot(Rl)  # hubs in the lower's body frame
    lo_l = (hl - yl[0:3]).dot(Rl)
    f = wake_thrust_factors(up_l.tolist(), thrust_u, lo_l.tolist(), clean_l, kt)
    return merge_wake_factors(f, float(np.mean(up_l[:, 2]) - np.mean(lo_l[:, 2])))


def coupled_wake_factors(pair: CoupledPair) -> np.ndarray:
    """Thrust factors of every rotor of a coupled stack (the lower's in the upper's wake)."""
    b, y = pair.body, pair.plant.state
    out = np.ones(b.params.n_rotors)
    lo = list(b.lower.rotor_indices)
    if not lo:
        return out
    up = list(b.upper.rotor_indices)
    kt = b.params.k_thrust
    w = y[N_RIGID:]
    out[lo] = pair.wake().factors(
        [float(kt * w[i] ** 2) for i in up], [float(kt * w[i] ** 2) for i in lo]
    )
    return out
