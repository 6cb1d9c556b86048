"""The world's wake refresh (`coupling.wake.wake_thrust_factors`, 50 Hz) evaluates each upper
rotor's slipstream strength once and skips the `Slipstream` records; pinned here to the plain
double loop over `slipstream` it replaced: the same factors to the bit."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from firmware_emu.coupling.aero import RHO_LAB, induced_velocity_hover
from firmware_emu.coupling.wake import (
    HORC_PROP,
    WAKE_MIXING_ONSET_M,
    WAKE_SPREAD_RATE,
    disk_overlap_fraction,
    fixed_speed_thrust_ratio,
    slipstream,
    wake_thrust_factors,
)
from firmware_emu.physics.vehicles import HORC250


def _plain(
    upper: Sequence[Sequence[float]],
    thrusts: Sequence[float],
    lower: Sequence[Sequence[float]],
    clean: Sequence[float],
    k_thrust: float,
    mixing_rate: float,
) -> tuple[float, ...]:
    prop, rho, R = HORC_PROP, RHO_LAB, HORC_PROP.radius_m
    factors = []
    for pl, t0 in zip(lower, clean, strict=True):
        if t0 <= 0.0:
            factors.append(1.0)
            continue
        omega = math.sqrt(t0 / k_thrust)
        v0 = induced_velocity_hover(t0, rho, prop.area_m2)
        vp = prop.pitch_speed(omega)
        cover, loss = 0.0, 0.0
        for pu, tu in zip(upper, thrusts, strict=True):
            if tu <= 0.0:
                continue
            s = slipstream(tu, R, pu[2] - pl[2], rho, mixing_rate, WAKE_MIXING_ONSET_M)
            f = disk_overlap_fraction(R, s.radius_m, math.hypot(pu[0] - pl[0], pu[1] - pl[1]))
            if f > 0.0:
                cover += f
                loss += f * (1.0 - fixed_speed_thrust_ratio(s.speed_m_s, v0, vp))
        if cover > 1.0:
            loss /= cover
        factors.append(1.0 - loss)
    return tuple(factors)


def test_wake_thrust_factors_equal_the_plain_double_loop_bit_for_bit() -> None:
    rng = np.random.default_rng(4)
    hubs = np.array([r.position_m for r in HORC250.rotors])
    kt = HORC250.k_thrust
    t_hover = HORC250.mass_kg * 9.81 / 4
    lossy = 0
    for k in range(400):
        offset = np.array([*rng.normal(0.0, 0.15, 2), rng.uniform(-0.3, 1.5)])
        upper = [tuple(p) for p in hubs + offset + rng.normal(0.0, 0.01, (4, 3))]  # np.float64s
        lower = [tuple(float(x) for x in p) for p in hubs]
        thrusts = list(t_hover * rng.uniform(-0.2, 1.5, 4))  # some off (≤ 0)
        clean = [float(x) for x in t_hover * rng.uniform(-0.2, 1.5, 4)]
        mixing = WAKE_SPREAD_RATE if k % 3 else 0.0
        got = wake_thrust_factors(upper, thrusts, lower, clean, kt, mixing_rate=mixing)
        want = _plain(upper, thrusts, lower, clean, kt, mixing)
        assert np.array(got).tobytes() == np.array(want).tobytes(), f"case {k}"
        lossy += any(f < 1.0 for f in got)
    assert lossy > 100  # most cases put lower rotors in a slipstream
