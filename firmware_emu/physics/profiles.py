"""Open-loop input profiles (pure functions of time)."""

from __future__ import annotations

import math

import numpy as np

from firmware_emu.physics.vehicles import VehicleParams


def luukkonen_profile(t: float, omega_h: float) -> np.ndarray:
    """Rotor speeds [rad/s] of Luukkonen (2011) §3's validation input, rotors 1–4.

    0–0.5 s: all at ω_h + 662 τ(1−τ)(1−2τ), τ = t/0.5 (climb, then stop);
    0.5–1.0 s: ω4 up and ω2 down by 0.05 ω_h sin(2π(t − 0.5)/0.5) (roll);
    1.0–1.5 s: the same with ω3 up and ω1 down (pitch);
    1.5–2.0 s: ω1 and ω3 up, ω2 and ω4 down, same shape (yaw).
    """
    w = np.full(4, omega_h)
    if t < 0.5:
        tau = t / 0.5
        w += 662.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        return w
    if t >= 2.0:
        return w
    seg = int((t - 0.5) // 0.5)  # 0 roll, 1 pitch, 2 yaw
    d = 0.05 * omega_h * math.sin(2.0 * math.pi * (t - 0.5 - 0.5 * seg) / 0.5)
    if seg == 0:
        w[3] += d
        w[1] -= d
    elif seg == 1:
        w[2] += d
        w[0] -= d
    else:
        w[0] += d
        w[2] += d
        w[1] -= d
        w[3] -= d
    return w


def luukkonen_omega_fn(params: VehicleParams):  # type: ignore[no-untyped-def]
    omega_h = params.hover_omega_rad_s
    return lambda t: luukkonen_profile(t, omega_h)
