"""The compiled (numba) kernels of the rigid-body model in `firmware_emu.physics.dynamics`.

`dynamics` is the readable model (equations in its docstring) and the `Plant` around these
kernels; this module holds only what numba compiles, and the packing of a vehicle's constants
into the flat float64 arrays the kernels take:

- ``c``: the scalars, at the ``C_*`` indices below (mass, inertia, rotor coefficients, drag,
  motor lag, g, the ground, and the ESC pulse range and full-throttle rotor speed);
- ``rotors``: a (3, n) array, the rows the rotors' x and y body positions [m] and spins (±1).

Fixed-step classical RK4 with the inputs held over the call. `rk4_steps` evaluates the stages
into buffers allocated once per call, element by element, with the operations (and their order)
of the array expressions ``y + 0.5 * dt * k1``, ``y + dt * k3`` and
``y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)``, so the same bits (pinned in
tests/firmware_emu/physics/test_kernels.py against those expressions, compiled); without the
allocation of every stage it costs about half as much. ``fastmath`` stays off: no reassociation,
no fused multiply-adds.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from firmware_emu.physics.vehicles import G, VehicleParams

# Indices into ``c``.
C_M, C_IXX, C_IYY, C_IZZ, C_KT, C_KTAU = range(6)
C_DX, C_DY, C_DZ, C_TAU, C_G, C_GROUND_Z, C_GROUND_ON = range(6, 13)
C_PULSE_MIN, C_PULSE_MAX, C_OMEGA_MAX = range(13, 16)
N_CONST = 16


def pack_constants(params: VehicleParams, ground_z: float | None = 0.0) -> np.ndarray:
    """A vehicle's scalars as the ``c`` array of the kernels (no ground if ``ground_z`` is
    None)."""
    c = np.zeros(N_CONST)
    c[C_M] = params.mass_kg
    c[C_IXX], c[C_IYY], c[C_IZZ] = params.inertia_kg_m2
    c[C_KT] = params.k_thrust
    c[C_KTAU] = params.k_torque
    c[C_DX], c[C_DY], c[C_DZ] = params.drag_kg_s
    c[C_TAU] = params.motor.time_constant_s
    c[C_G] = G
    c[C_GROUND_Z] = 0.0 if ground_z is None else ground_z
    c[C_GROUND_ON] = 0.0 if ground_z is None else 1.0
    m = params.motor
    c[C_PULSE_MIN], c[C_PULSE_MAX], c[C_OMEGA_MAX] = (
        m.pulse_min_us,
        m.pulse_max_us,
        m.omega_max_rad_s,
    )
    return c


def pack_rotors(params: VehicleParams) -> np.ndarray:
    """The rotors' geometry as the (3, n) ``rotors`` array: x [m], y [m], spin [±1]."""
    return np.array(
        [
            [r.position_m[0] for r in params.rotors],
            [r.position_m[1] for r in params.rotors],
            [float(r.spin) for r in params.rotors],
        ],
        dtype=np.float64,
    )


@njit(cache=True, fastmath=False)
def derivative_into(
    dy: np.ndarray,
    y: np.ndarray,
    omega_cmd: np.ndarray,
    c: np.ndarray,
    rotors: np.ndarray,
    eta: np.ndarray,
    f_ext: np.ndarray,
    m_ext: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """dy/dt of the model (`dynamics` docstring) written into ``dy``."""
    n = rotors.shape[1]
    m = c[C_M]
    ixx = c[C_IXX]
    iyy = c[C_IYY]
    izz = c[C_IZZ]
    kt = c[C_KT]
    ktau = c[C_KTAU]
    tau = c[C_TAU]
    phi = y[6]
    th = y[7]
    psi = y[8]
    p = y[9]
    q = y[10]
    r = y[11]
    thrust = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    for i in range(n):
        if tau > 0.0:
            w = y[12 + i]
            dy[12 + i] = (omega_cmd[i] - w) / tau
        else:
            w = omega_cmd[i]
            dy[12 + i] = 0.0
        if w < 0.0:
            w = 0.0
        ti = eta[i] * kt * w * w
        thrust += ti
        mx += rotors[1, i] * ti
        my -= rotors[0, i] * ti
        mz += rotors[2, i] * ktau * w * w
    sphi = np.sin(phi)
    cphi = np.cos(phi)
    sth = np.sin(th)
    cth = np.cos(th)
    spsi = np.sin(psi)
    cpsi = np.cos(psi)
    r13 = cphi * sth * cpsi + sphi * spsi
    r23 = cphi * sth * spsi - sphi * cpsi
    r33 = cphi * cth
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = (thrust * r13 - c[C_DX] * y[3] + f_ext[0]) / m
    dy[4] = (thrust * r23 - c[C_DY] * y[4] + f_ext[1]) / m
    dy[5] = (thrust * r33 - c[C_DZ] * y[5] + f_ext[2]) / m - c[C_G]
    tth = sth / cth
    dy[6] = p + sphi * tth * q + cphi * tth * r
    dy[7] = cphi * q - sphi * r
    dy[8] = (sphi * q + cphi * r) / cth
    dy[9] = (mx + m_ext[0] + (iyy - izz) * q * r) / ixx
    dy[10] = (my + m_ext[1] + (izz - ixx) * p * r) / iyy
    dy[11] = (mz + m_ext[2] + (ixx - iyy) * p * q) / izz


@njit(cache=True, fastmath=False)
def derivative(
    y: np.ndarray,
    omega_cmd: np.ndarray,
    c: np.ndarray,
    rotors: np.ndarray,
    eta: np.ndarray,
    f_ext: np.ndarray,
    m_ext: np.ndarray,
) -> np.ndarray:  # pragma: no cover - compiled
    """dy/dt as a new array."""
    dy = np.zeros_like(y)
    derivative_into(dy, y, omega_cmd, c, rotors, eta, f_ext, m_ext)
    return dy


@njit(cache=True, fastmath=False)
def rk4_steps(
    y: np.ndarray,
    omega_cmd: np.ndarray,
    n_steps: int,
    dt: float,
    c: np.ndarray,
    rotors: np.ndarray,
    eta: np.ndarray,
    f_ext: np.ndarray,
    m_ext: np.ndarray,
) -> tuple[np.ndarray, int, float]:  # pragma: no cover - compiled
    """Advance ``n_steps`` RK4 steps with inputs held; returns (new y, contacts, max impact
    speed). ``y`` itself is not written."""
    y = y.copy()
    size = y.shape[0]
    k1 = np.zeros(size)
    k2 = np.zeros(size)
    k3 = np.zeros(size)
    k4 = np.zeros(size)
    stage = np.empty(size)
    half_dt = 0.5 * dt
    sixth_dt = dt / 6.0
    contacts = 0
    impact = 0.0
    for _ in range(n_steps):
        derivative_into(k1, y, omega_cmd, c, rotors, eta, f_ext, m_ext)
        for j in range(size):
            stage[j] = y[j] + half_dt * k1[j]
        derivative_into(k2, stage, omega_cmd, c, rotors, eta, f_ext, m_ext)
        for j in range(size):
            stage[j] = y[j] + half_dt * k2[j]
        derivative_into(k3, stage, omega_cmd, c, rotors, eta, f_ext, m_ext)
        for j in range(size):
            stage[j] = y[j] + dt * k3[j]
        derivative_into(k4, stage, omega_cmd, c, rotors, eta, f_ext, m_ext)
        for j in range(size):
            y[j] = y[j] + sixth_dt * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if c[C_GROUND_ON] > 0.5 and y[2] < c[C_GROUND_Z]:
            speed = np.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5])
            if speed > impact:
                impact = speed
            contacts += 1
            y[2] = c[C_GROUND_Z]
            for j in (3, 4, 5, 6, 7, 9, 10, 11):
                y[j] = 0.0
    return y, contacts, impact


@njit(cache=True, fastmath=False)
def step_pulses(
    y: np.ndarray,
    pulses_us: tuple[float, ...],
    n_steps: int,
    dt: float,
    c: np.ndarray,
    rotors: np.ndarray,
    eta: np.ndarray,
    f_ext: np.ndarray,
    m_ext: np.ndarray,
) -> tuple[np.ndarray, int, float]:  # pragma: no cover - compiled
    """`Plant.omega_from_pulses` then `rk4_steps`, in one call (the pulses a tuple: no array
    to build per call). The clamp is numpy's ``minimum(maximum(frac, 0), 1)`` written out (NaN
    passes through, as there)."""
    n = len(pulses_us)
    omega_cmd = np.empty(n)
    lo = c[C_PULSE_MIN]
    span = c[C_PULSE_MAX] - lo
    for i in range(n):
        frac = (pulses_us[i] - lo) / span
        if not (frac >= 0.0 or frac != frac):
            frac = 0.0
        if not (frac <= 1.0 or frac != frac):
            frac = 1.0
        omega_cmd[i] = c[C_OMEGA_MAX] * frac
    y, contacts, impact = rk4_steps(y, omega_cmd, n_steps, dt, c, rotors, eta, f_ext, m_ext)
    if c[C_TAU] <= 0.0:
        for i in range(n):
            w = omega_cmd[i]
            y[12 + i] = w if (w >= 0.0 or w != w) else 0.0
    return y, contacts, impact
