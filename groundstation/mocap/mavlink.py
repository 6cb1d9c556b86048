"""Motion capture over UDP as MAVLink ATT_POS_MOCAP (pymavlink), both ends.

Why MAVLink: ATT_POS_MOCAP (#138) is the standard message for an external motion-capture pose
(time_usec, attitude quaternion w-x-y-z, position x-y-z), so the emulator's feed is what a
Vicon/MAVLink bridge or PX4/ArduPilot tooling would also speak. One datagram per body per
frame; the body is the MAVLink system id (quad1 = 1, quad2 = 2, …).

Frames: MAVLink positions are NED. quadlink's inertial frame is x forward (north), y left,
z up, so NED = diag(1, −1, −1)·ours, and the attitude's Euler angles map as (φ, −θ, −ψ) — the
same diag(1, −1, −1) as the body → IMU conversion (THESIS-NOTES eq. 4.5).
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from groundstation.mocap.frame import MocapFrame

COMPONENT_ID = 197  # MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY: "an external pose source"


def _quat_zyx(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )


def _yaw_from_quat(w: float, x: float, y: float, z: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class MocapEncoder:
    """Packs poses of one body as ATT_POS_MOCAP datagrams."""

    def __init__(self, system_id: int) -> None:
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=COMPONENT_ID)

    def encode(
        self,
        t: float,
        position: tuple[float, float, float],
        roll: float,
        pitch: float,
        yaw: float,
    ) -> bytes:
        """Pose in quadlink's frame (z up) at time t [s] → one MAVLink frame (NED)."""
        q = _quat_zyx(roll, -pitch, -yaw)
        msg = self.mav.att_pos_mocap_encode(
            max(0, round(t * 1e6)), list(q), position[0], -position[1], -position[2]
        )
        return bytes(msg.pack(self.mav))


class MocapDecoder:
    """Parses ATT_POS_MOCAP datagrams back into `MocapFrame`s keyed by system id."""

    def __init__(self) -> None:
        self.mav = mavlink.MAVLink(None)
        self.mav.robust_parsing = True
        self.bad = 0

    def feed(self, data: bytes) -> list[tuple[int, MocapFrame]]:
        out: list[tuple[int, MocapFrame]] = []
        try:
            msgs = self.mav.parse_buffer(data) or []
        except mavlink.MAVError:
            self.bad += 1
            return out
        for m in msgs:
            if m.get_type() != "ATT_POS_MOCAP":
                continue
            w, x, y, z = m.q
            yaw_ned = _yaw_from_quat(w, x, y, z)
            frame = MocapFrame(m.time_usec / 1e6, (m.x, -m.y, -m.z), -yaw_ned)
            out.append((m.get_srcSystem(), frame))
        return out
