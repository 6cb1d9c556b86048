"""High-level (ground-station) control: pure functions and frozen parameter data.

Nothing here reads a clock, a port or a file; time, when needed, is an argument.
"""

from groundstation.control.errors import ControlError
from groundstation.control.frames import body_to_imu, imu_to_body, wrap_angle, yaw_body_to_imu
from groundstation.control.highlevel import HighLevelController, HLOutput, HLParams, to_setpoint
from groundstation.control.inversion import G_STANDARD, AttitudeThrust, invert_small_angle
from groundstation.control.limits import WIRE_TILT_LIMIT_RAD, Limits, Saturation, apply_limits
from groundstation.control.pd import PDGains, pd_acceleration
from groundstation.control.thrust_map import ThrustMap

__all__ = [
    "G_STANDARD",
    "WIRE_TILT_LIMIT_RAD",
    "AttitudeThrust",
    "ControlError",
    "HLOutput",
    "HLParams",
    "HighLevelController",
    "Limits",
    "PDGains",
    "Saturation",
    "ThrustMap",
    "apply_limits",
    "body_to_imu",
    "imu_to_body",
    "invert_small_angle",
    "pd_acceleration",
    "to_setpoint",
    "wrap_angle",
    "yaw_body_to_imu",
]
