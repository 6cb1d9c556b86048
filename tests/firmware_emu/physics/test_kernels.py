"""The compiled RK4 (`kernels.rk4_steps`, stages evaluated element by element into buffers)
pinned to the plain array expressions it replaced, compiled the same way: the same state to the
bit, with and without motor lag, wake factors, external wrenches and ground contacts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numba import njit

from firmware_emu.physics import kernels
from firmware_emu.physics.dynamics import N_RIGID, Plant
from firmware_emu.physics.vehicles import HORC250, LUUKKONEN2011, VehicleParams


@njit(cache=False)
def _rk4_steps_plain(y, omega_cmd, n_steps, dt, c, rotors, eta, f_ext, m_ext):  # type: ignore[no-untyped-def]
    """RK4 as array expressions (the kernel before its stages went into buffers)."""
    contacts = 0
    impact = 0.0
    for _ in range(n_steps):
        k1 = kernels.derivative(y, omega_cmd, c, rotors, eta, f_ext, m_ext)
        k2 = kernels.derivative(y + 0.5 * dt * k1, omega_cmd, c, rotors, eta, f_ext, m_ext)
        k3 = kernels.derivative(y + 0.5 * dt * k2, omega_cmd, c, rotors, eta, f_ext, m_ext)
        k4 = kernels.derivative(y + dt * k3, omega_cmd, c, rotors, eta, f_ext, m_ext)
        y = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if c[kernels.C_GROUND_ON] > 0.5 and y[2] < c[kernels.C_GROUND_Z]:
            speed = np.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5])
            if speed > impact:
                impact = speed
            contacts += 1
            y[2] = c[kernels.C_GROUND_Z]
            for j in (3, 4, 5, 6, 7, 9, 10, 11):
                y[j] = 0.0
    return y, contacts, impact


NO_LAG = dataclasses.replace(
    HORC250, name="horc250-no-lag", motor=dataclasses.replace(HORC250.motor, time_constant_s=0.0)
)


@pytest.mark.parametrize("params", [HORC250, LUUKKONEN2011, NO_LAG], ids=lambda p: p.name)
def test_rk4_steps_equals_the_array_expressions_bit_for_bit(params: VehicleParams) -> None:
    rng = np.random.default_rng(11)
    n = params.n_rotors
    c = kernels.pack_constants(params, 0.0)
    rotors = kernels.pack_rotors(params)
    contacts = 0
    for k in range(200):
        y = Plant.hover_state(params, float(rng.uniform(0.0, 0.3)))  # low: contacts happen
        y[3:12] += rng.normal(0.0, 0.5, 9)
        y[N_RIGID:] *= rng.uniform(0.7, 1.3, n)
        omega = params.hover_omega_rad_s * rng.uniform(-0.1, 1.5, n)  # some below 0
        eta = rng.uniform(0.8, 1.0, n)
        f_ext, m_ext = rng.normal(0.0, 0.5, 3), rng.normal(0.0, 0.01, 3)
        n_steps = int(rng.integers(1, 12))
        y0 = y.copy()
        got = kernels.rk4_steps(y, omega, n_steps, 1e-3, c, rotors, eta, f_ext, m_ext)
        want = _rk4_steps_plain(y, omega, n_steps, 1e-3, c, rotors, eta, f_ext, m_ext)
        assert got[0].tobytes() == want[0].tobytes(), f"case {k}: {got[0]} != {want[0]}"
        assert got[1:] == want[1:]
        assert y.tobytes() == y0.tobytes()  # the input state is not written
        contacts += got[1]
    assert contacts > 0  # the ground projection was compared too


def test_step_takes_any_sequence_of_pulses_as_float64() -> None:
    pulses = (1500, 1520.0, np.float32(1480.5), 1500)  # ints, a float32: all become float64
    a = Plant(HORC250, Plant.hover_state(HORC250, 1.0))
    b = Plant(HORC250, Plant.hover_state(HORC250, 1.0))
    c = Plant(HORC250, Plant.hover_state(HORC250, 1.0))
    a.step(pulses, 0.005)
    b.step(np.array(pulses, dtype=np.float64), 0.005)
    c.step_omega(c.omega_from_pulses(list(pulses)), 0.005)
    assert a.state.tobytes() == b.state.tobytes() == c.state.tobytes()
