"""The ground station's decisions per vehicle and for the fleet, pure.

Time and inputs are arguments.

`VehicleStation` is one vehicle's high-level tick (PD position law, interception, joint control of
a coupled stack, gain schedules) from motion capture to a set point; `Fleet` ticks them all and
detects coupling from motion capture; `AlphaBetaFilter` estimates velocity; `Geofence` and
`validate_target` refuse bad operator set points; `VehicleConfig` is what the station knows of a
vehicle. Errors: `StationError` (root) and its `ValidationError`.
"""

from groundstation.station.config import HORC250, VehicleConfig, default_vehicles
from groundstation.station.errors import StationError, ValidationError
from groundstation.station.estimation import AlphaBetaFilter, AlphaBetaParams
from groundstation.station.fleet import CouplingPlan, Fleet
from groundstation.station.types import StationConfig, StationMode, StationTick
from groundstation.station.validation import Geofence, validate_target
from groundstation.station.vehicle import VehicleStation

__all__ = [
    "HORC250",
    "AlphaBetaFilter",
    "AlphaBetaParams",
    "CouplingPlan",
    "Fleet",
    "Geofence",
    "StationConfig",
    "StationError",
    "StationMode",
    "StationTick",
    "ValidationError",
    "VehicleConfig",
    "VehicleStation",
    "default_vehicles",
    "validate_target",
]
