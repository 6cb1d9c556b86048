"""Vehicle parameter sets as data, with units and sources.

Body frame: x forward, y left, z up (thrust along +z_b), as in THESIS-NOTES §1.
Rotors are data: each rotor has a position in the body frame and a spin sign, so plus, X
and 8-rotor coupled bodies are the same code in `dynamics.py`.

Spin convention: ``spin = +1`` means the rotor's reaction torque on the body is along +z_b
(``Mz += k_tau * omega**2``); ``spin = -1`` means along -z_b.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

G = 9.81  # m/s², THESIS-NOTES §2


@dataclass(frozen=True)
class Rotor:
    """One rotor: position of its hub in the body frame [m] and spin sign (±1)."""

    position_m: tuple[float, float, float]
    spin: int


@dataclass(frozen=True)
class MotorModel:
    """ESC + motor: pulse width → steady-state rotor speed, with first-order lag.

    Steady-state speed is linear in throttle fraction (a common, adequate model for a
    fixed-timing ESC): ``omega_ss = omega_max * clip((pulse - pulse_min)/(pulse_max - pulse_min))``.
    Below ``pulse_min_us`` the motor is stopped.
    """

    omega_max_rad_s: float  # rotor speed at full throttle [rad/s]
    time_constant_s: float = 0.0  # first-order motor lag [s]; 0 means no lag
    pulse_min_us: float = 1100.0  # ESC pulse at which the motor starts (idle) [µs]
    pulse_max_us: float = 2000.0  # ESC pulse at full throttle [µs]

    def omega_from_pulse(self, pulse_us: float) -> float:
        """Steady-state rotor speed [rad/s] for an ESC pulse [µs]."""
        frac = (pulse_us - self.pulse_min_us) / (self.pulse_max_us - self.pulse_min_us)
        return self.omega_max_rad_s * min(max(frac, 0.0), 1.0)

    def pulse_from_omega(self, omega_rad_s: float) -> float:
        """Inverse of `omega_from_pulse` on its unsaturated range [µs]."""
        frac = omega_rad_s / self.omega_max_rad_s
        return self.pulse_min_us + frac * (self.pulse_max_us - self.pulse_min_us)


@dataclass(frozen=True)
class VehicleParams:
    """A rigid multirotor. Units in the field names' comments; every set cites its source."""

    name: str
    mass_kg: float  # [kg]
    inertia_kg_m2: tuple[float, float, float]  # diagonal Ixx, Iyy, Izz about the CG [kg·m²]
    k_thrust: float  # T = k_thrust ω² [N/(rad/s)²]
    k_torque: float  # τ = k_torque ω² [N·m/(rad/s)²]
    rotors: tuple[Rotor, ...]
    motor: MotorModel
    drag_kg_s: tuple[float, float, float] = (0.0, 0.0, 0.0)  # linear drag F = -D v [kg/s]
    source: str = ""
    notes: str = field(default="", compare=False)

    @property
    def n_rotors(self) -> int:
        return len(self.rotors)

    @property
    def arm_length_m(self) -> float:
        """Largest horizontal hub distance from the CG [m]."""
        return max(math.hypot(r.position_m[0], r.position_m[1]) for r in self.rotors)

    @property
    def hover_omega_rad_s(self) -> float:
        """Rotor speed at which all rotors together carry the weight [rad/s]."""
        return math.sqrt(self.mass_kg * G / (self.n_rotors * self.k_thrust))

    @property
    def hover_pulse_us(self) -> float:
        """ESC pulse that holds hover in steady state [µs]."""
        return self.motor.pulse_from_omega(self.hover_omega_rad_s)

    @property
    def max_thrust_n(self) -> float:
        """Total thrust at full throttle [N]."""
        return self.n_rotors * self.k_thrust * self.motor.omega_max_rad_s**2

    def with_drag(self, drag_kg_s: tuple[float, float, float]) -> VehicleParams:
        from dataclasses import replace

        return replace(self, drag_kg_s=drag_kg_s)

    def with_motor(self, motor: MotorModel) -> VehicleParams:
        from dataclasses import replace

        return replace(self, motor=motor)


def plus_rotors(
    arm_m: float, spins: tuple[int, int, int, int] = (-1, 1, -1, 1)
) -> tuple[Rotor, ...]:
    """Plus layout of THESIS-NOTES §1: rotor 1 at +x, 2 at +y, 3 at −x, 4 at −y.

    With the default spins this gives exactly the thesis's moments (2.3):
    ``M = [l(T2 − T4), l(T3 − T1), τ2 + τ4 − τ1 − τ3]``.
    """
    pos = ((arm_m, 0.0, 0.0), (0.0, arm_m, 0.0), (-arm_m, 0.0, 0.0), (0.0, -arm_m, 0.0))
    return tuple(Rotor(p, s) for p, s in zip(pos, spins, strict=True))


def x_rotors(arm_m: float) -> tuple[Rotor, ...]:
    """X layout: front-left, front-right, rear-right, rear-left; diagonals share spin."""
    a = arm_m / math.sqrt(2.0)
    pos = ((a, a, 0.0), (a, -a, 0.0), (-a, -a, 0.0), (-a, a, 0.0))
    spins = (-1, 1, -1, 1)
    return tuple(Rotor(p, s) for p, s in zip(pos, spins, strict=True))


def luukkonen_rotors(arm_m: float) -> tuple[Rotor, ...]:
    """Luukkonen (2011) numbering: 1 at +x, 2 at −y, 3 at −x, 4 at +y.

    Gives τφ = l k (ω4² − ω2²), τθ = l k (ω3² − ω1²), τψ = b(−ω1² + ω2² − ω3² + ω4²).
    """
    pos = ((arm_m, 0.0, 0.0), (0.0, -arm_m, 0.0), (-arm_m, 0.0, 0.0), (0.0, arm_m, 0.0))
    return tuple(Rotor(p, s) for p, s in zip(pos, (-1, 1, -1, 1), strict=True))


def mixer_imu(rotors: tuple[Rotor, ...]) -> np.ndarray:
    """Mixing table (n_rotors × 3) for roll, pitch, yaw commands in the IMU frame.

    The IMU frame is diag(1, −1, −1) of the body frame (THESIS-NOTES §4, eq. 4.5): x forward,
    y right, z down. A positive IMU roll command raises rotors at +y_b; a positive IMU pitch
    command (nose up in FRD, i.e. body pitch negative) raises rotors at +x_b; a positive IMU yaw
    command (clockwise seen from above) raises rotors whose reaction torque is along −z_b.
    Columns are normalised so the largest entry is 1.
    """
    xs = np.array([r.position_m[0] for r in rotors])
    ys = np.array([r.position_m[1] for r in rotors])
    spins = np.array([float(r.spin) for r in rotors])
    table = np.column_stack(
        [
            ys / max(np.max(np.abs(ys)), 1e-12),
            xs / max(np.max(np.abs(xs)), 1e-12),
            -spins,
        ]
    )
    table[np.abs(table) < 1e-12] = 0.0
    return table


# ---------------------------------------------------------------------------
# Luukkonen 2011, "Modelling and control of quadcopter", Aalto University, table 1;
# thesis table 3.1. Arm length from Luukkonen (not in table 3.1); drag 0.25 kg/s per axis.
# Motor speed limit is not in the source: 1.5 × hover speed, no lag (the validation profile
# commands speeds directly).
_LUUK_KT = 2.980e-6
LUUKKONEN2011 = VehicleParams(
    name="luukkonen2011",
    mass_kg=0.468,
    inertia_kg_m2=(4.856e-3, 4.856e-3, 8.801e-3),
    k_thrust=_LUUK_KT,
    k_torque=1.140e-7,
    rotors=luukkonen_rotors(0.225),
    motor=MotorModel(omega_max_rad_s=1.5 * math.sqrt(0.468 * G / (4 * _LUUK_KT))),
    drag_kg_s=(0.0, 0.0, 0.0),
    source="Luukkonen 2011 (Aalto), table 1; thesis table 3.1",
    notes="Validation profile turns on drag 0.25 kg/s with with_drag().",
)
LUUKKONEN_DRAG_KG_S = (0.25, 0.25, 0.25)


# ---------------------------------------------------------------------------
# HORC quad (thesis ch. 4.1, tables 2.2, 4.1–4.3): 520 g, FPV 250 frame, 5" props,
# RCTimer 1806-2300KV on 3S, ~400 g thrust per motor, hover 1.28 N per motor.
@dataclass(frozen=True)
class MassElement:
    """A component for the inertia estimate: point mass or solid box at an offset [kg, m]."""

    name: str
    mass_kg: float
    offset_m: tuple[float, float, float]
    box_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def inertia(self) -> np.ndarray:
        x, y, z = self.offset_m
        a, b, c = self.box_m
        m = self.mass_kg
        own = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        return own + m * np.array([y * y + z * z, x * x + z * z, x * x + y * y])


def _horc_components(arm_m: float) -> tuple[MassElement, ...]:
    """Mass budget of the HORC quad (520 g) for the inertia estimate.

    Component masses are typical catalogue values for the parts in thesis table 4.1
    (1806 motor 18 g + 5" prop 5 g, SimonK 12 A ESC 10 g, FPV 250 carbon arms ~15 g each);
    the remainder (battery, APM 2.6, XBee, plates, wiring) is lumped into a central box of
    0.10 × 0.10 × 0.06 m, sized to the FPV 250 centre plates and the 3S pack.
    """
    elems: list[MassElement] = []
    dirs = ((1, 0), (0, 1), (-1, 0), (0, -1))
    for i, (dx, dy) in enumerate(dirs):
        elems.append(MassElement(f"motor+prop {i + 1}", 0.023, (dx * arm_m, dy * arm_m, 0.01)))
        elems.append(MassElement(f"esc {i + 1}", 0.010, (dx * 0.06, dy * 0.06, 0.0)))
        # arm as a slender box from the centre to the hub
        box = (arm_m, 0.02, 0.005) if dx else (0.02, arm_m, 0.005)
        elems.append(MassElement(f"arm {i + 1}", 0.015, (dx * arm_m / 2, dy * arm_m / 2, 0.0), box))
    used = sum(e.mass_kg for e in elems)
    elems.append(
        MassElement(
            "core (battery, APM, XBee, plates)", 0.520 - used, (0, 0, 0), (0.10, 0.10, 0.06)
        )
    )
    return tuple(elems)


def estimate_inertia(elements: tuple[MassElement, ...]) -> tuple[float, float, float]:
    """Diagonal inertia about the origin [kg·m²] of a set of mass elements."""
    total = sum((e.inertia() for e in elements), np.zeros(3))
    return (float(total[0]), float(total[1]), float(total[2]))


HORC_ARM_M = 0.125  # FPV 250: 250 mm motor-to-motor diagonal → 125 mm hub radius
HORC_COMPONENTS = _horc_components(HORC_ARM_M)
# 400 g (3.92 N) per motor at full throttle (table 4.2); omega_max is an estimate for a
# 2300 KV motor on a loaded 3S pack (~75 % of the 2673 rad/s no-load speed) → k_T from them.
_HORC_OMEGA_MAX = 2000.0
_HORC_KT = 0.400 * G / _HORC_OMEGA_MAX**2
HORC250 = VehicleParams(
    name="horc250",
    mass_kg=0.520,
    inertia_kg_m2=estimate_inertia(HORC_COMPONENTS),
    k_thrust=_HORC_KT,
    k_torque=0.015 * _HORC_KT,  # τ/T ≈ 15 mm, typical of 5-inch props (estimate)
    rotors=plus_rotors(HORC_ARM_M),
    motor=MotorModel(omega_max_rad_s=_HORC_OMEGA_MAX, time_constant_s=0.03),
    drag_kg_s=(0.1, 0.1, 0.1),
    source="thesis ch. 4.1 and tables 2.2, 4.1-4.3; inertia, k_torque, omega_max estimated",
    notes="Inertia from HORC_COMPONENTS by parallel-axis sum; motor lag 30 ms (estimate).",
)

VEHICLES: dict[str, VehicleParams] = {v.name: v for v in (LUUKKONEN2011, HORC250)}


def get_vehicle(name: str) -> VehicleParams:
    """Look a parameter set up by name; raises KeyError listing the known names."""
    try:
        return VEHICLES[name]
    except KeyError:
        raise KeyError(f"unknown vehicle {name!r}; known: {', '.join(sorted(VEHICLES))}") from None
