"""The `luukkonen2011` scenario: the open-loop validation profile of Luukkonen (2011) §3.

No controller: rotor speeds follow the published profile. The run integrates it twice, with
the fixed-step RK4 of the simulator and with `solve_ivp(RK45)` at rtol 1e-10 (the method of
MATLAB's ode45, which the thesis used), and reports how far apart they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_emu.physics.dynamics import simulate_reference, simulate_rk4
from firmware_emu.physics.profiles import luukkonen_omega_fn
from firmware_emu.physics.vehicles import LUUKKONEN2011, LUUKKONEN_DRAG_KG_S
from firmware_emu.scenarios.base import ScenarioResult
from firmware_emu.scenarios.metrics import Criterion

DURATION_S = 2.0


@dataclass
class OpenLoopRun:
    t: np.ndarray
    states: np.ndarray  # RK4
    reference: np.ndarray  # solve_ivp RK45
    omega: np.ndarray  # (n, 4) rotor speeds applied [rad/s]
    result: ScenarioResult


def run_luukkonen(duration_s: float = DURATION_S, dt: float = 1e-3, seed: int = 0) -> OpenLoopRun:
    vehicle = LUUKKONEN2011.with_drag(LUUKKONEN_DRAG_KG_S)
    fn = luukkonen_omega_fn(vehicle)
    t, ys = simulate_rk4(vehicle, fn, duration_s, dt)
    ref = simulate_reference(vehicle, fn, t, rtol=1e-10)
    pos_err = float(np.max(np.abs(ys[:, :3] - ref[:, :3])))
    ang_err = float(np.max(np.abs(ys[:, 6:9] - ref[:, 6:9])))
    final = ys[-1]
    crit = (
        Criterion("rk4_vs_rk45_position_error_m", pos_err, 1e-6),
        Criterion("rk4_vs_rk45_angle_error_rad", ang_err, 1e-5),
    )
    metrics = {c.name: c.value for c in crit} | {
        "final_x_m": float(final[0]),
        "final_y_m": float(final[1]),
        "final_z_m": float(final[2]),
        "final_roll_rad": float(final[6]),
        "final_pitch_rad": float(final[7]),
        "final_yaw_rad": float(final[8]),
        "hover_omega_rad_s": vehicle.hover_omega_rad_s,
    }
    result = ScenarioResult("luukkonen2011", seed, all(c.ok for c in crit), crit, metrics)
    omega = np.array([fn(float(ti)) for ti in t])
    return OpenLoopRun(t, ys, ref, omega, result)
