"""The ground station's own vehicle and station configuration, as data.

The ground station never imports the emulator: what it knows of a vehicle (mass, hover pulse,
ESC range, gains) is written down here, the way it would be measured on the bench. The numbers
of `HORC250` are the thesis's experimental vehicle (THESIS-NOTES §3): mass 520 g, ESC pulse
1100–2000 µs, and the hover pulse 1613.08 µs the emulator's motor model gives for that mass (on
hardware: the pulse read at a steady hover). A test checks them against
`firmware_emu.physics.vehicles`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from groundstation.control.highlevel import HLParams
from groundstation.control.limits import Limits
from groundstation.control.pd import PDGains
from groundstation.control.thrust_map import ThrustMap
from groundstation.control.trim import TrimParams
from groundstation.station.types import StationConfig

# Position PD gains of the lockstep scenarios (ζ ≈ 0.6 in x, y; ≈ 0.85 in z); 1/s², 1/s.
DEFAULT_GAINS = PDGains(kp=(2.0, 2.0, 2.0), kd=(1.7, 1.7, 2.4))


@dataclass(frozen=True)
class VehicleConfig:
    """What the station must know of one vehicle to fly it."""

    name: str  # station-side name, also the log's vehicle name (letter, then [A-Za-z0-9_])
    mass_kg: float = 0.520  # [kg] thesis ch. 4.1 (HORC quad, without coupling assembly)
    hover_pulse_us: float = 1613.08  # collective ESC pulse at hover [µs]
    pulse_min_us: float = 1100.0  # ESC idle pulse [µs] (thesis: 1100–2000 µs)
    pulse_max_us: float = 2000.0  # ESC full-throttle pulse [µs]
    gains: PDGains = DEFAULT_GAINS
    limits: Limits = field(default_factory=Limits)  # ±20° roll/pitch (the v1 wire range)
    # Integral trim on the position error (not in the thesis, whose law is PD only): removes
    # the steady offset a residual IMU bias leaves after a shortened calibration (1° of bias
    # is 85 mm at Kp = 2). None: the thesis's PD.
    trim: TrimParams | None = field(default_factory=TrimParams)
    source: str = "thesis ch. 4.1 (HORC quad); hover pulse from the emulator's motor model"
    # Geometry, for drawing only (the log's Foxglove 3D scene): rotors in a plus layout at
    # `arm_length_m` from the centre [m], propeller radius [m].
    arm_length_m: float = 0.125  # FPV 250 frame: 250 mm motor to motor
    rotor_radius_m: float = 0.0635  # 5 in propellers
    geometry_source: str = "HORC 250 (thesis ch. 4.1): FPV 250 frame, 5 in props"

    def thrust_map(self) -> ThrustMap:
        return ThrustMap.tuned_for_hover(
            self.mass_kg,
            self.hover_pulse_us,
            pulse_min_us=self.pulse_min_us,
            pulse_max_us=self.pulse_max_us,
        )

    def hl_params(self) -> HLParams:
        """The high-level controller's data: mass, hover-tuned thrust map, gains, limits."""
        return HLParams(
            gains=self.gains, mass_kg=self.mass_kg, thrust_map=self.thrust_map(), limits=self.limits
        )

    def station_config(self) -> StationConfig:
        return StationConfig(trim=self.trim)

    def renamed(self, name: str) -> VehicleConfig:
        return replace(self, name=name)


HORC250 = VehicleConfig(name="quad1")


def default_vehicles(n: int) -> tuple[VehicleConfig, ...]:
    """quad1 … quadN, all HORC250."""
    return tuple(HORC250.renamed(f"quad{i + 1}") for i in range(n))
