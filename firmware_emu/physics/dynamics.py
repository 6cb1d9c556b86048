"""Rigid-body multirotor dynamics (THESIS-NOTES §1), rotors as data.

State vector ``y`` (float64): ``[x, y, z, vx, vy, vz, φ, θ, ψ, p, q, r, ω_1 … ω_n]``:
inertial position and velocity (z up), Z-Y-X Euler angles, body rates (FLU) and, last, the
rotor speeds [rad/s] (used when the motor model has a lag; without lag they equal the command).

Forces and moments, for each rotor i at body position (x_i, y_i) with spin s_i and thrust
factor η_i (1 unless a wake model says otherwise):
``T_i = η_i k_T ω_i²``, ``M = [Σ y_i T_i, −Σ x_i T_i, Σ s_i k_τ ω_i²]`` (plus layout → eq. 2.3),
``m a = [0, 0, −m g] + R [0, 0, ΣT_i] − D v + F_ext`` (eq. 2.2 plus Luukkonen's linear drag),
``I ω̇ + ω × (I ω) = M + M_ext`` (eq. 2.5, with the corrected 3.22–3.24), ``I`` diagonal
(principal body axes, `VehicleParams.inertia_kg_m2`; a coupled stack reaches the plant through
`coupling.CoupledBody.integrator_params`, which refuses a tensor with products of inertia),
Euler rates from (3.19–3.21), motor lag ``ω̇_i = (ω_cmd,i − ω_i)/τ_m``.

The integrator is fixed-step classical RK4 with zero-order hold on the commands, compiled
with numba in `firmware_emu.physics.kernels` (a pure-Python RK4 step costs ~30 µs, too slow for
100× real time at 1 kHz; the compiled one costs well under 1 µs). `Plant.step` maps the pulses
to rotor speeds inside the same compiled call (`kernels.step_pulses`: the operations of
`omega_from_pulses` in the same order, so the same bits; one call per LL period, all its RK4
steps inside, instead of a dozen small numpy operations around it).
``simulate_reference`` integrates the same derivative with ``scipy.integrate.solve_ivp`` (RK45,
the method of MATLAB's ode45) for validation; scipy loads only when it is called.

Ground: an optional flat ground at ``ground_z``. Contact is a projection after each step:
below the ground the vehicle is put back on it, at rest and level (an inelastic landing).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from firmware_emu.physics import kernels
from firmware_emu.physics.vehicles import VehicleParams

X, Y, Z, VX, VY, VZ, PHI, THETA, PSI, P, Q, R = range(12)
N_RIGID = 12


def derivative(
    params: VehicleParams,
    y: np.ndarray,
    omega_cmd: np.ndarray,
    f_ext: np.ndarray | None = None,
    m_ext: np.ndarray | None = None,
    thrust_factor: np.ndarray | None = None,
) -> np.ndarray:
    """State derivative dy/dt (for tests and analysis; the integrators call the kernel)."""
    n = params.n_rotors
    return kernels.derivative(
        np.asarray(y, dtype=np.float64),
        np.asarray(omega_cmd, dtype=np.float64),
        kernels.pack_constants(params, None),
        kernels.pack_rotors(params),
        np.ones(n) if thrust_factor is None else np.asarray(thrust_factor, dtype=np.float64),
        np.zeros(3) if f_ext is None else np.asarray(f_ext, dtype=np.float64),
        np.zeros(3) if m_ext is None else np.asarray(m_ext, dtype=np.float64),
    )


@dataclass
class ContactRecord:
    """Ground contact bookkeeping of a plant."""

    steps: int = 0  # integration steps that ended below the ground
    max_impact_speed_m_s: float = 0.0


class Plant:
    """One rigid body integrated in fixed RK4 steps with zero-order-held ESC pulses.

    Pure: it owns no clock; ``step`` advances the state by the duration it is given.
    """

    def __init__(
        self,
        params: VehicleParams,
        state0: np.ndarray | None = None,
        dt: float = 1e-3,
        ground_z: float | None = 0.0,
    ) -> None:
        self.params = params
        self.dt = dt
        self.ground_z = ground_z
        self._c = kernels.pack_constants(params, ground_z)
        self._rotors = kernels.pack_rotors(params)
        n = params.n_rotors
        self.state = np.zeros(N_RIGID + n) if state0 is None else np.array(state0, dtype=float)
        if self.state.shape != (N_RIGID + n,):
            raise ValueError(f"state must have {N_RIGID + n} entries, got {self.state.shape}")
        self.thrust_factor = np.ones(n)
        self.f_ext = np.zeros(3)  # external force, inertial frame [N]
        self.m_ext = np.zeros(3)  # external moment, body frame [N·m]
        self.contact = ContactRecord()
        self.t = 0.0
        self._n_steps: tuple[float, int] = (math.nan, 0)  # last (duration, its step count)

    @staticmethod
    def hover_state(params: VehicleParams, z: float = 1.0, yaw: float = 0.0) -> np.ndarray:
        """State at rest at altitude ``z`` with every rotor at hover speed."""
        y = np.zeros(N_RIGID + params.n_rotors)
        y[Z] = z
        y[PSI] = yaw
        y[N_RIGID:] = params.hover_omega_rad_s
        return y

    def omega_from_pulses(self, pulses_us: Sequence[float]) -> np.ndarray:
        """Steady-state rotor speeds [rad/s] for ESC pulses [µs] (`MotorModel`, vectorised)."""
        m = self.params.motor
        frac = (np.asarray(pulses_us, dtype=np.float64) - m.pulse_min_us) / (
            m.pulse_max_us - m.pulse_min_us
        )
        return m.omega_max_rad_s * np.minimum(np.maximum(frac, 0.0), 1.0)

    def step(self, pulses_us: Sequence[float], duration: float) -> None:
        """Advance ``duration`` seconds with ESC pulses held (ZOH), in steps of ``dt``: the same
        state, to the bit, as ``step_omega(omega_from_pulses(pulses_us), duration)``."""
        n_steps = self._steps_for(duration)
        y, contacts, impact = kernels.step_pulses(
            self.state,
            tuple(map(float, pulses_us)),  # float64s, as np.asarray(pulses_us, float) makes them
            n_steps,
            self.dt,
            self._c,
            self._rotors,
            self.thrust_factor,
            self.f_ext,
            self.m_ext,
        )
        self.state = y
        self.t += n_steps * self.dt
        if contacts:
            self.contact.steps += contacts
            self.contact.max_impact_speed_m_s = max(self.contact.max_impact_speed_m_s, impact)

    def _steps_for(self, duration: float) -> int:
        """RK4 steps in ``duration`` (refused unless a multiple of ``dt``); the last one kept."""
        last, n = self._n_steps
        if duration == last:
            return n
        n_steps = max(1, round(duration / self.dt))
        if abs(n_steps * self.dt - duration) > 1e-9 * max(1.0, duration):
            raise ValueError(f"duration {duration} s is not a multiple of dt {self.dt} s")
        self._n_steps = (duration, n_steps)
        return n_steps

    def step_omega(self, omega_cmd: np.ndarray, duration: float) -> None:
        """Advance ``duration`` seconds with rotor-speed commands [rad/s] held."""
        n_steps = self._steps_for(duration)
        omega_cmd = np.asarray(omega_cmd, dtype=np.float64)
        y, contacts, impact = kernels.rk4_steps(
            self.state,
            omega_cmd,
            n_steps,
            self.dt,
            self._c,
            self._rotors,
            self.thrust_factor,
            self.f_ext,
            self.m_ext,
        )
        if self.params.motor.time_constant_s <= 0.0:
            y[N_RIGID:] = np.maximum(omega_cmd, 0.0)
        self.state = y
        self.t += n_steps * self.dt
        if contacts:
            self.contact.steps += contacts
            self.contact.max_impact_speed_m_s = max(self.contact.max_impact_speed_m_s, impact)

    @property
    def ground_z_or_zero(self) -> float:
        return 0.0 if self.ground_z is None else self.ground_z

    @property
    def on_ground(self) -> bool:
        return self.ground_z is not None and self.state[Z] <= self.ground_z + 1e-9


OmegaFn = Callable[[float], np.ndarray]


def simulate_rk4(
    params: VehicleParams,
    omega_fn: OmegaFn,
    t_end: float,
    dt: float = 1e-3,
    state0: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop RK4 with a continuous input ω(t) evaluated at each stage (no ZOH).

    Returns (t, states) sampled at every step. No ground. Used to validate the integrator
    against ``simulate_reference`` on the Luukkonen profile.
    """
    c, rotors = kernels.pack_constants(params, None), kernels.pack_rotors(params)
    n = params.n_rotors
    eta, zero = np.ones(n), np.zeros(3)
    y = np.zeros(N_RIGID + n) if state0 is None else np.array(state0, dtype=float)
    n_steps = round(t_end / dt)
    ts = np.arange(n_steps + 1) * dt
    out = np.empty((n_steps + 1, y.size))
    out[0] = y

    def f(t: float, yy: np.ndarray) -> np.ndarray:
        return kernels.derivative(yy, omega_fn(t), c, rotors, eta, zero, zero)

    for k in range(n_steps):
        t = ts[k]
        k1 = f(t, y)
        k2 = f(t + 0.5 * dt, y + 0.5 * dt * k1)
        k3 = f(t + 0.5 * dt, y + 0.5 * dt * k2)
        k4 = f(t + dt, y + dt * k3)
        y = y + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k + 1] = y
    return ts, out


def simulate_reference(
    params: VehicleParams,
    omega_fn: OmegaFn,
    t_eval: np.ndarray,
    state0: np.ndarray | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> np.ndarray:
    """The same model through ``solve_ivp(method="RK45")`` (ode45's method); states at t_eval."""
    from scipy.integrate import solve_ivp  # ~0.4 s to import: only the validation needs it

    c, rotors = kernels.pack_constants(params, None), kernels.pack_rotors(params)
    n = params.n_rotors
    eta, zero = np.ones(n), np.zeros(3)
    y0 = np.zeros(N_RIGID + n) if state0 is None else np.array(state0, dtype=float)

    def f(t: float, yy: np.ndarray) -> np.ndarray:
        return kernels.derivative(yy, omega_fn(t), c, rotors, eta, zero, zero)

    sol = solve_ivp(
        f,
        (float(t_eval[0]), float(t_eval[-1])),
        y0,
        method="RK45",
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
    )
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return np.asarray(sol.y.T)
