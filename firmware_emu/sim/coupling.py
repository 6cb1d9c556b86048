"""What a coupling scenario needs besides the foundation's runner: the world's coupling
config, the ground station's downwash map, trim, joint parameters and coupling plan.

The emulator builds the data the ground station would measure on real vehicles (the coupled
hover pulse, the downwash table) from its own models (`coupling`, `aero`); the ground station
only ever receives the data (it never imports `firmware_emu`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from firmware_emu.coupling.body import couple_bodies, with_assembly
from firmware_emu.coupling.mechanics import CouplingConfig
from firmware_emu.coupling.wake import wake_thrust_factors
from firmware_emu.physics.vehicles import G, VehicleParams
from firmware_emu.scenarios.base import CouplingSpec
from groundstation.control.downwash import DownwashMap
from groundstation.control.joint import JointParams
from groundstation.control.limits import Limits
from groundstation.scenarios.pair import PairConfig, PairData
from groundstation.station.fleet import CouplingPlan
from groundstation.station.types import StationConfig

DOWNWASH_DZ_M = (0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 4.0)
DOWNWASH_LATERAL_M = (0.0, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6)
_DIRECTIONS_RAD = (0.0, math.pi / 8, math.pi / 4)  # plus layout: 0..45° covers all by symmetry


def world_coupling(spec: CouplingSpec) -> CouplingConfig:
    return CouplingConfig(
        upper=spec.upper,
        lower=spec.lower,
        lower_active=spec.lower_active,
        offset_m=spec.intercept.linkage_offset_m,
        magnet=spec.magnet,
    )


@lru_cache(maxsize=8)
def downwash_map(params: VehicleParams) -> DownwashMap:
    """Mean wake thrust factor of a vehicle hovering under another one at equal yaw.

    The upper at its hover thrust; the lower at the rotor speed at which it hovers *in* the
    wake (the factor depends on inflow/ω, and the lower spins faster to make up the loss: a
    fixed point, 8 iterations). The lateral offset is averaged over directions 0, 22.5°, 45°.
    """
    T = params.mass_kg * G / params.n_rotors
    hubs = np.array([r.position_m for r in params.rotors])
    upper_thrust = [T] * params.n_rotors
    low = [(float(x), float(y), float(z)) for x, y, z in hubs]

    def at(dz: float, lateral: float, a: float) -> float:
        shift = np.array([lateral * math.cos(a), lateral * math.sin(a), dz])
        up = [(float(x), float(y), float(z)) for x, y, z in hubs + shift]
        eta = 1.0
        for _ in range(8):
            clean = [T / eta] * params.n_rotors
            eta = float(np.mean(wake_thrust_factors(up, upper_thrust, low, clean, params.k_thrust)))
        return eta

    def factor(dz: float, lateral: float) -> float:
        return float(np.mean([at(dz, lateral, a) for a in _DIRECTIONS_RAD]))

    return DownwashMap.from_function(factor, DOWNWASH_DZ_M, DOWNWASH_LATERAL_M)


def coupled_hover(
    upper: VehicleParams, lower: VehicleParams, spec: CouplingSpec
) -> tuple[float, float, float]:
    """(m_T [kg], common hover pulse [µs], mean wake factor of the lower's rotors [-]).

    Equal pulses give equal rotor speeds; the wake factor then does not depend on the speed
    (`aero.wake_thrust_factors` depends on inflow/ω only), so the stack hovers where
    ``k_T ω² (n_upper + Σ η_lower) = m_T g``.
    """
    p = spec.intercept
    body = couple_bodies(upper, lower, p.linkage_offset_m, p.yaw_offset_rad, spec.lower_active)
    rot = body.params.rotors
    up = [rot[i].position_m for i in body.upper.rotor_indices]
    lo = [rot[i].position_m for i in body.lower.rotor_indices]
    eta = (
        wake_thrust_factors(up, [1.0] * len(up), lo, [1.0] * len(lo), upper.k_thrust)
        if lo and spec.wake
        else (1.0,) * len(lo)
    )
    m_t = body.params.mass_kg
    w = math.sqrt(m_t * G / (upper.k_thrust * (len(up) + sum(eta))))
    if w >= upper.motor.omega_max_rad_s:
        raise ValueError(f"the stack cannot hover: needs {w:.0f} rad/s per rotor")
    mean_eta = float(np.mean(eta)) if lo else math.nan
    return m_t, upper.motor.pulse_from_omega(w), mean_eta


def joint_params(upper: VehicleParams, lower: VehicleParams, spec: CouplingSpec) -> JointParams:
    return PairConfig(spec.upper, spec.lower, pair_data(upper, lower, spec)).joint(Limits())


def pair_data(upper: VehicleParams, lower: VehicleParams, spec: CouplingSpec) -> PairData:
    """What the ground station must know of the pair (`groundstation.scenarios.pair`),
    computed from the models; ``upper``/``lower`` are the bare vehicles. The shipped
    `horc250_pair.json` is this for two HORC250s and the default coupling (a test checks)."""
    c = world_coupling(spec)
    up = with_assembly(upper, c.assembly, c.offset_m, c.vehicle_height_m)
    lo = with_assembly(lower, c.assembly, c.offset_m, c.vehicle_height_m)
    m_t, pulse, _ = coupled_hover(upper, lower, spec)
    dw = downwash_map(lo)
    return PairData(
        upper_mass_kg=up.mass_kg,
        upper_hover_pulse_us=up.hover_pulse_us,
        lower_mass_kg=lo.mass_kg,
        lower_hover_pulse_us=lo.hover_pulse_us,
        stack_mass_kg=m_t,
        stack_hover_pulse_us=pulse,
        linkage_offset_m=spec.intercept.linkage_offset_m,
        lower_active=spec.lower_active,
        downwash_dz_m=dw.dz_m,
        downwash_lateral_m=dw.lateral_m,
        downwash_factor=dw.factor,
        pulse_min_us=upper.motor.pulse_min_us,
        pulse_max_us=upper.motor.pulse_max_us,
        source=f"firmware-emu pair-data: {upper.name} above {lower.name}, models of "
        "firmware_emu.coupling.body (stack), .wake (downwash), .vehicles (assembly)",
    )


def station_config(spec: CouplingSpec, flight: VehicleParams) -> StationConfig:
    """Station options of a vehicle of the coupling pair (``flight``: it with its assembly)."""
    return StationConfig(
        trim=spec.trim, downwash=downwash_map(flight) if spec.downwash_ff else None
    )


def coupling_plan(spec: CouplingSpec, upper: VehicleParams, lower: VehicleParams) -> CouplingPlan:
    """The ground station's plan; ``upper``/``lower`` are the bare vehicles."""
    return CouplingPlan(
        upper=spec.upper,
        lower=spec.lower,
        intercept=spec.intercept,
        schedule=spec.schedule,
        joint=joint_params(upper, lower, spec),
        joint_schedule=spec.joint_schedule,
    )
