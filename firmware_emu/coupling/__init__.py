"""Mid-flight coupling (THESIS-NOTES §7): the coupling assembly and coupled body, magnet capture
and its impact, the upper's wake on the lower (momentum theory), and the world's coupling
mechanics. Pure. Errors: `CouplingError` (root) and its `AeroError`.
"""

from firmware_emu.coupling.aero import (
    TABLE_2_2_DISK_AREA_M2,
    TABLE_2_2_RHO,
    TABLE_2_2_THRUST_PER_ROTOR_N,
    air_density,
    coaxial_hover,
    coaxial_power_factor,
    disk_area,
    ideal_power_hover,
    induced_velocity_climb,
    induced_velocity_hover,
)
from firmware_emu.coupling.body import (
    DEFAULT_ASSEMBLY,
    CouplingAssembly,
    assembly_arm_m,
    couple_bodies,
    gravity_moment_about,
    thesis_offset_moment,
    with_assembly,
)
from firmware_emu.coupling.capture import (
    CaptureFailure,
    CaptureResult,
    RigidState,
    attempt_capture,
    capture_envelope,
)
from firmware_emu.coupling.errors import AeroError, CouplingError
from firmware_emu.coupling.impact import (
    BodyMotion,
    capture_disturbance,
    inelastic_capture,
    momentum_transfer,
)
from firmware_emu.coupling.mechanics import (
    ZERO_WRENCH,
    CaptureEvent,
    CoupledPair,
    CouplingConfig,
    attempt,
    bounce,
    check_coupling_inertia,
    couple,
    face_gap,
    load_solvers,
    magnet_wrench,
)
from firmware_emu.coupling.plant_wake import coupled_wake_factors, pair_wake_factors
from firmware_emu.coupling.wake import (
    HORC_PROP,
    disk_overlap_fraction,
    fixed_speed_thrust_ratio,
    slipstream,
    wake_thrust_factor,
    wake_thrust_factors,
)

__all__ = [
    "DEFAULT_ASSEMBLY",
    "HORC_PROP",
    "TABLE_2_2_DISK_AREA_M2",
    "TABLE_2_2_RHO",
    "TABLE_2_2_THRUST_PER_ROTOR_N",
    "ZERO_WRENCH",
    "AeroError",
    "BodyMotion",
    "CaptureEvent",
    "CaptureFailure",
    "CaptureResult",
    "CoupledPair",
    "CouplingAssembly",
    "CouplingConfig",
    "CouplingError",
    "RigidState",
    "air_density",
    "assembly_arm_m",
    "attempt",
    "attempt_capture",
    "bounce",
    "capture_disturbance",
    "capture_envelope",
    "check_coupling_inertia",
    "coaxial_hover",
    "coaxial_power_factor",
    "couple",
    "couple_bodies",
    "coupled_wake_factors",
    "disk_area",
    "disk_overlap_fraction",
    "face_gap",
    "fixed_speed_thrust_ratio",
    "gravity_moment_about",
    "ideal_power_hover",
    "induced_velocity_climb",
    "induced_velocity_hover",
    "inelastic_capture",
    "load_solvers",
    "magnet_wrench",
    "momentum_transfer",
    "pair_wake_factors",
    "slipstream",
    "thesis_offset_moment",
    "wake_thrust_factor",
    "wake_thrust_factors",
    "with_assembly",
]
