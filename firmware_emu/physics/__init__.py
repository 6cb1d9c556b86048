"""The vehicles' physics: parameter sets with sources, the 12-state rigid body (`dynamics`: the
model, `Plant` and a `solve_ivp` reference; its compiled numba RK4 in `kernels`), the IMU
model and open-loop input profiles. Pure.
"""

from firmware_emu.physics.dynamics import (
    N_RIGID,
    PHI,
    PSI,
    THETA,
    VX,
    VZ,
    Plant,
    Z,
    derivative,
    simulate_reference,
    simulate_rk4,
)
from firmware_emu.physics.imu import Imu, ImuParams, ImuSample
from firmware_emu.physics.profiles import luukkonen_omega_fn, luukkonen_profile
from firmware_emu.physics.rotations import euler_zyx, rot_z, rotation_zyx, skew, vec3
from firmware_emu.physics.vehicles import (
    HORC250,
    LUUKKONEN2011,
    LUUKKONEN_DRAG_KG_S,
    VEHICLES,
    G,
    MotorModel,
    Rotor,
    VehicleParams,
    get_vehicle,
    mixer_imu,
    plus_rotors,
    x_rotors,
)

__all__ = [
    "HORC250",
    "LUUKKONEN2011",
    "LUUKKONEN_DRAG_KG_S",
    "N_RIGID",
    "PHI",
    "PSI",
    "THETA",
    "VEHICLES",
    "VX",
    "VZ",
    "G",
    "Imu",
    "ImuParams",
    "ImuSample",
    "MotorModel",
    "Plant",
    "Rotor",
    "VehicleParams",
    "Z",
    "derivative",
    "euler_zyx",
    "get_vehicle",
    "luukkonen_omega_fn",
    "luukkonen_profile",
    "mixer_imu",
    "plus_rotors",
    "rot_z",
    "rotation_zyx",
    "simulate_reference",
    "simulate_rk4",
    "skew",
    "vec3",
    "x_rotors",
]
