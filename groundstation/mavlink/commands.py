"""Commands from MAVLink clients, translated into the runtime's own requests. Pure.

COMMAND_LONG ARM_DISARM (param2 = 21196: forced, a KILL) and NAV_LAND, and
SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED, LOCAL_OFFSET_NED, BODY_* frames) become
`VehicleAction` / `SetTarget` requests, validated by `StationCore.handle` exactly as the
operator's are (geofence, altitude, calibration, armed state), so a client can never arm or fly
a vehicle that the runtime would refuse. The runtime's answer becomes a COMMAND_ACK (MAV_RESULT
from `result_code`) and, for a refusal, its reason as STATUSTEXT. After the operator's KILL of a
vehicle, arming it over MAVLink is refused until the operator arms it again from the station:
the operator's KILL always wins. Every command, and what became of it, is a line in the
`CommandAudit` with the client's address.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as mav

from groundstation.bus import RequestResult, SetTarget, UiRequest, VehicleAction, VehicleView
from groundstation.mavlink.audit import CommandAudit
from groundstation.mavlink.frames import (
    frd_offset_to_ned,
    ned_to_world,
    world_to_ned,
    yaw_ned_to_world,
    yaw_world_to_ned,
)
from groundstation.mavlink.replies import Replies

FORCE_DISARM = 21196.0  # MAV_CMD_COMPONENT_ARM_DISARM param2: disarm even in flight
# SET_POSITION_TARGET_LOCAL_NED type_mask bits
IGNORE_POSITION = 0b111
IGNORE_YAW = 1 << 10
ABSOLUTE_FRAMES = (mav.MAV_FRAME_LOCAL_NED,)
OFFSET_FRAMES = (mav.MAV_FRAME_LOCAL_OFFSET_NED,)
BODY_FRAMES = (mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED, mav.MAV_FRAME_BODY_FRD)

Views = Callable[[str], VehicleView | None]


@dataclass
class _Asked:
    """A request of ours waiting for the runtime's answer."""

    request: UiRequest
    sysid: int
    command: int | None  # MAV_CMD_… for a COMMAND_LONG; None for a position target
    client: tuple[int, int]  # (system, component) of the client that asked
    source: str  # its address
    what: str  # for the audit: "arm quad1"


def result_code(result: RequestResult) -> int:
    """The MAV_RESULT for the runtime's answer: ACCEPTED; TEMPORARILY_REJECTED while the vehicle
    calibrates; FAILED when the vehicle refused or never answered; DENIED when the runtime's own
    validation refused it (geofence, altitude, mode, armed state)."""
    if result.ok:
        return int(mav.MAV_RESULT_ACCEPTED)
    m = result.message.lower()
    if "calibrat" in m:
        return int(mav.MAV_RESULT_TEMPORARILY_REJECTED)
    if "refused by the vehicle" in m or "no acknowledgement" in m or "link lost" in m:
        return int(mav.MAV_RESULT_FAILED)
    return int(mav.MAV_RESULT_DENIED)


def command_name(cmd: int) -> str:
    e = mav.enums["MAV_CMD"].get(cmd)
    return e.name.removeprefix("MAV_CMD_") if e is not None else f"command {cmd}"


class CommandTranslator:
    """Owns the requests waiting for answers and the kill latch (vehicles the operator
    killed); is handed the system-id map, the vehicles' views, the replies queue and the
    audit, which its owner (`MavlinkBridge`) owns."""

    def __init__(
        self, sysids: Mapping[str, int], view: Views, replies: Replies, audit: CommandAudit
    ) -> None:
        self.sysids = dict(sysids)
        self.names = {i: n for n, i in self.sysids.items()}
        self.view = view
        self.replies = replies
        self.audit = audit
        self.killed: set[str] = set()
        self.asked: list[_Asked] = []

    def on_operator(self, req: UiRequest) -> None:
        """The operator's request: a KILL latches the vehicles it kills against MAVLink
        arming; the operator's own arm releases the latch."""
        if not isinstance(req, VehicleAction):
            return
        names = list(self.sysids) if req.vehicle == "*" else [req.vehicle]
        if req.action == "kill":
            self.killed.update(n for n in names if n in self.sysids)
        elif req.action == "arm":
            self.killed.difference_update(names)

    def command_long(
        self, t: float, msg: Any, src: tuple[int, int], source: str
    ) -> list[UiRequest]:
        cmd = int(msg.command)
        name = self.names.get(int(msg.target_system))
        if name is None:  # another system's (or a broadcast): not ours to answer
            self.audit.line(t, source, f"{command_name(cmd)} for system {msg.target_system} "
                            "ignored: no such vehicle", "ignored")  # fmt: skip
            return []
        sysid = self.sysids[name]
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 >= 0.5:
                action = "arm"
            elif math.isclose(msg.param2, FORCE_DISARM):
                action = "kill"
            else:
                action = "disarm"
        elif cmd == mav.MAV_CMD_NAV_LAND:
            action = "land"
        else:
            self.replies.ack(sysid, cmd, mav.MAV_RESULT_UNSUPPORTED, src)
            self.audit.line(t, source, f"{command_name(cmd)} for {name} refused: not supported",
                            "refused unsupported")  # fmt: skip
            return []
        what = f"{action} {name}"
        if any(a.sysid == sysid and a.command == cmd for a in self.asked):
            self.replies.ack(sysid, cmd, mav.MAV_RESULT_IN_PROGRESS, src)  # a client's retry
            self.audit.line(t, source, f"{what}: a retry, in progress", "retry")
            return []
        if action == "arm" and name in self.killed:
            reason = f"{name} was killed by the operator: arm it from the station first"
            self.replies.ack(sysid, cmd, mav.MAV_RESULT_DENIED, src)
            self.replies.text(sysid, mav.MAV_SEVERITY_WARNING, f"refused: {reason}")
            self.audit.line(t, source, f"{what} refused: {reason}", "refused killed")
            return []
        req = VehicleAction(name, action)
        self.asked.append(_Asked(req, sysid, cmd, src, source, what))
        self.audit.line(t, source, f"{what} (client {src[0]}:{src[1]}): asked", f"asked {action}")
        return [req]

    def position_target(
        self, t: float, msg: Any, src: tuple[int, int], source: str
    ) -> list[UiRequest]:
        name = self.names.get(int(msg.target_system))
        if name is None:
            self.audit.line(t, source, f"position target for system {msg.target_system} "
                            "ignored: no such vehicle", "ignored")  # fmt: skip
            return []
        sysid = self.sysids[name]
        frame, mask = int(msg.coordinate_frame), int(msg.type_mask)
        try:
            if mask & IGNORE_POSITION == IGNORE_POSITION:
                raise ValueError("only position targets are flown (type_mask ignores position)")
            target = self._target_world(name, frame, (msg.x, msg.y, msg.z))
        except ValueError as e:
            self.replies.text(sysid, mav.MAV_SEVERITY_WARNING, f"refused: {name}: {e}")
            self.audit.line(t, source, f"position target for {name} refused: {e}",
                            "refused target")  # fmt: skip
            return []
        v = self.view(name)
        if mask & IGNORE_YAW:
            yaw = 0.0 if v is None else v.yaw_sp
        else:
            yaw = yaw_ned_to_world(float(msg.yaw))
        req = SetTarget(name, target, yaw)
        what = f"{name} position target ({target[0]:.2f}, {target[1]:.2f}, {target[2]:.2f}) m"
        self.asked.append(_Asked(req, sysid, None, src, source, what))
        self.audit.line(t, source, f"{what} (client {src[0]}:{src[1]}): asked", "asked target")
        return [req]

    def _target_world(
        self, name: str, frame: int, xyz: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """The target in quadlink's frame; ValueError saying why not."""
        if frame in ABSOLUTE_FRAMES:
            return ned_to_world(xyz)
        if frame not in OFFSET_FRAMES + BODY_FRAMES:
            raise ValueError(
                f"coordinate frame {frame} not supported (use MAV_FRAME_LOCAL_NED, "
                "LOCAL_OFFSET_NED or BODY_FRD)"
            )
        v = self.view(name)
        if v is None or v.position is None:
            raise ValueError("a relative target needs motion capture of the vehicle")
        here = world_to_ned(v.position)
        if frame in BODY_FRAMES:
            heading = yaw_world_to_ned(v.yaw or 0.0)
            off = frd_offset_to_ned(xyz, heading)
        else:
            off = (float(xyz[0]), float(xyz[1]), float(xyz[2]))
        return ned_to_world(tuple(h + o for h, o in zip(here, off, strict=True)))

    def owns(self, result: RequestResult) -> bool:
        """Whether `result` answers one of our requests (by identity: the UI's are others)."""
        return any(a.request is result.request for a in self.asked)

    def on_result(self, t: float, result: RequestResult) -> bool:
        """The runtime's answer to a request; True (and answered over MAVLink) if it was ours."""
        asked = next((a for a in self.asked if a.request is result.request), None)
        if asked is None:
            return False
        self.asked.remove(asked)
        code = result_code(result)
        if asked.command is not None:
            self.replies.ack(asked.sysid, asked.command, code, asked.client)
        if not result.ok:
            name = self.names[asked.sysid]
            why = result.message if name in result.message else f"{name}: {result.message}"
            self.replies.text(asked.sysid, mav.MAV_SEVERITY_WARNING, f"refused: {why}")
            self.audit.line(t, asked.source, f"{asked.what} refused by the runtime: "
                            f"{result.message}", "refused by the runtime")  # fmt: skip
        else:
            if asked.command is None:
                self.replies.text(asked.sysid, mav.MAV_SEVERITY_INFO, result.message)
            self.audit.line(t, asked.source, f"{asked.what} accepted", "accepted")
        return True
