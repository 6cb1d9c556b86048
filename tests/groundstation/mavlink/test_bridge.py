"""The MAVLink bridge's core, pure, against the runtime's own pure core (`StationCore`): MAVLink
messages in, the runtime's validation deciding, COMMAND_ACK and STATUSTEXT out; explicit times."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mav

from groundstation.bus import EventRecord, RequestResult, VehicleAction
from groundstation.mavlink.bridge import MavlinkBridge
from groundstation.mavlink.frames import (
    frd_offset_to_ned,
    ned_to_world,
    world_to_ned,
    yaw_ned_to_world,
    yaw_world_to_ned,
)
from groundstation.mavlink.replies import statustext
from groundstation.mavlink.streams import CUSTOM_MODES, system_status
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol import v2
from groundstation.protocol.messages import (
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import vehicle_decoder
from groundstation.runtime.core import StationCore
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.vehicle import VehiclePort
from groundstation.station.config import default_vehicles

GCS = mav.MAVLink(None, srcSystem=255, srcComponent=190)
TLM = Telemetry(
    t=10.0, mode=VehicleMode.DISARMED, led_on=False, calibration_remaining_s=0.0, armed=False,
    failsafe=Failsafe.NONE, attitude=(0.1, -0.2, 0.3), rates=(0.0, 0.0, 0.0),
    pulses_us=(1000.0,) * 4, loop_rate_hz=200.0, frames_good=0, frames_bad=0, bytes_skipped=0,
    last_seq=None, last_seq_t=None,
)  # fmt: skip


def decoded(msg: Any) -> Any:
    """`msg` as a client sends it: packed by the GCS, parsed back (source ids and all)."""
    parser = mav.MAVLink(None)
    (m,) = parser.parse_buffer(bytes(msg.pack(GCS)))
    return m


def arm_cmd(sysid: int, arm: bool = True, param2: float = 0.0) -> Any:
    return decoded(
        mav.MAVLink_command_long_message(
            sysid, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1.0 if arm else 0.0, param2,
            0, 0, 0, 0, 0,
        )
    )  # fmt: skip


def target(sysid: int, ned: tuple[float, float, float], frame: int = 1, yaw: float | None = None):
    mask = 0b110111111000 if yaw is None else 0b100111111000
    return decoded(
        mav.MAVLink_set_position_target_local_ned_message(
            0, sysid, 1, frame, mask, *ned, 0, 0, 0, 0, 0, 0, yaw or 0.0, 0
        )
    )


class Rig:
    """Two vehicles' StationCore with the bridge in front, joined as the runtime joins them."""

    def __init__(self) -> None:
        cfgs = default_vehicles(2)
        links = tuple(VehiclePort(c.name, f"loop://{c.name}", "v2") for c in cfgs)
        self.core = StationCore(cfgs, links, RuntimeSettings())
        self.bridge = MavlinkBridge([c.name for c in cfgs])
        self.dec = {c.name: vehicle_decoder() for c in cfgs}
        self.t = 0.0
        self.vt = 10.0
        self.ui_results: list[RequestResult] = []
        for c in cfgs:
            self.core.on_link(0.0, c.name, "connected", "test")

    def tlm(self, name: str = "quad1", **kw: object) -> None:
        self.vt += 0.1
        self.core.on_rx(self.t, name, v2.encode(replace(TLM, t=self.vt, **kw)))

    def send(self, msg: Any) -> None:
        for req in self.bridge.on_message(self.t, msg):
            self.core.handle(self.t, req)
        self.publish()

    def operator(self, req: VehicleAction) -> None:
        self.bridge.on_operator(self.t, req)
        self.core.handle(self.t, req)
        self.publish()

    def publish(self) -> None:
        events, results, _ = self.core.drain()
        for ev in events:
            self.bridge.on_event(self.t, ev)
        self.ui_results += [r for r in results if not self.bridge.on_result(self.t, r)]

    def step(self, pos: dict[str, tuple[float, float, float]] | None = None) -> list[Any]:
        self.t += 0.05
        for n, p in (pos or {"quad1": (0.0, 0.0, 0.0), "quad2": (0.0, 1.5, 0.0)}).items():
            self.core.on_mocap(self.t, n, MocapFrame(self.t, p, 0.0))
        self.core.tick(self.t)
        self.core.service(self.t)
        self.publish()
        self.bridge.on_snapshot(self.t, self.core.snapshot(self.t))
        return self.bridge.poll(self.t)

    def commands(self, name: str = "quad1") -> list[Command]:
        out = self.dec[name].feed(self.core.take_output(self.t, name))
        return [m for m in out if isinstance(m, Command)]

    def vehicle_acks(self, name: str, accepted: bool, reason: AckReason = AckReason.NONE) -> None:
        for c in self.commands(name):
            self.core.on_rx(
                self.t, name, v2.encode(CommandAck(c.kind, c.seq, accepted, "", reason))
            )
        self.publish()


def of(out: list[Any], kind: str, sysid: int | None = None) -> list[Any]:
    return [m for s, m in out if m.get_type() == kind and (sysid is None or s == sysid)]


def texts(out: list[Any], sysid: int | None = None) -> str:
    return "".join(m.text for m in of(out, "STATUSTEXT", sysid))


# ------------------------------------------------------------------- frames
def test_world_to_ned_flips_y_and_z_and_is_its_own_inverse() -> None:
    assert world_to_ned((1.0, 2.0, 3.0)) == (1.0, -2.0, -3.0)  # x north, y left → east, z up → down
    assert ned_to_world(world_to_ned((0.3, -0.7, 1.2))) == pytest.approx((0.3, -0.7, 1.2))
    assert yaw_world_to_ned(math.pi / 2) == pytest.approx(-math.pi / 2)  # left turn = west
    assert yaw_ned_to_world(yaw_world_to_ned(0.4)) == pytest.approx(0.4)
    # a body offset 1 m forward of a vehicle heading east (NED 90°) is 1 m east
    assert frd_offset_to_ned((1.0, 0.0, 0.0), math.pi / 2) == pytest.approx((0.0, 1.0, 0.0))


def test_local_position_ned_is_the_station_view_in_ned() -> None:
    r = Rig()
    out = r.step({"quad1": (1.0, 0.5, 1.2), "quad2": (0.0, 1.5, 0.0)})
    (lp,) = of(out, "LOCAL_POSITION_NED", 1)
    assert (lp.x, lp.y, lp.z) == pytest.approx((1.0, -0.5, -1.2))
    (lp2,) = of(out, "LOCAL_POSITION_NED", 2)
    assert (lp2.x, lp2.y, lp2.z) == pytest.approx((0.0, -1.5, 0.0))


def test_attitude_is_the_reported_imu_attitude_unchanged() -> None:
    r = Rig()
    r.tlm("quad1")
    out = r.step()
    (att,) = of(out, "ATTITUDE", 1)
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((0.1, -0.2, 0.3), abs=1e-3)  # wire
    assert not of(out, "ATTITUDE", 2)  # no telemetry of quad2 yet: nothing made up


# ------------------------------------------------------------------- heartbeat
def test_heartbeat_fields_follow_arming_mode_and_failsafe() -> None:
    r = Rig()
    (hb,) = of(r.step(), "HEARTBEAT", 1)
    assert hb.type == mav.MAV_TYPE_QUADROTOR and hb.autopilot == mav.MAV_AUTOPILOT_GENERIC
    assert hb.system_status == mav.MAV_STATE_UNINIT  # no telemetry yet
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    r.tlm("quad1", mode=VehicleMode.CALIBRATING, led_on=True, calibration_remaining_s=3.0)
    assert r.bridge.heartbeat("quad1").system_status == mav.MAV_STATE_UNINIT  # newest snapshot
    r.step()
    assert r.bridge.heartbeat("quad1").system_status == mav.MAV_STATE_CALIBRATING
    r.tlm("quad1")
    r.step()
    assert r.bridge.heartbeat("quad1").system_status == mav.MAV_STATE_STANDBY
    r.tlm("quad1", mode=VehicleMode.ARMED, armed=True, pulses_us=(1100.0,) * 4)
    r.step()
    hb = r.bridge.heartbeat("quad1")
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == mav.MAV_STATE_ACTIVE
    assert CUSTOM_MODES[hb.custom_mode] == "idle"
    r.send(target(1, (0.0, 0.0, -1.0)))
    r.step()
    hb = r.bridge.heartbeat("quad1")
    assert CUSTOM_MODES[hb.custom_mode] == "goto"
    assert hb.base_mode & mav.MAV_MODE_FLAG_GUIDED_ENABLED
    for stage, state in ((Failsafe.LEVEL_DESCEND, mav.MAV_STATE_CRITICAL),
                         (Failsafe.MOTORS_OFF, mav.MAV_STATE_EMERGENCY)):  # fmt: skip
        r.tlm("quad1", mode=VehicleMode.ARMED, armed=True, failsafe=stage)
        r.step()
        assert r.bridge.heartbeat("quad1").system_status == state


def test_streams_run_at_their_rates() -> None:
    r = Rig()
    r.tlm("quad1")
    counts: dict[str, int] = {}
    for _ in range(200):  # 10 s at 20 Hz
        for _, m in r.step():
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    per_vehicle = {k: v / 2 for k, v in counts.items()}
    assert per_vehicle["HEARTBEAT"] == pytest.approx(10, abs=1)
    assert per_vehicle["SYS_STATUS"] == pytest.approx(10, abs=1)
    assert per_vehicle["LOCAL_POSITION_NED"] == pytest.approx(100, abs=2)
    assert counts["ATTITUDE"] == pytest.approx(100, abs=2)  # quad1 only: quad2 sent no telemetry


# ------------------------------------------------------------------- commands
def test_arm_accepted_by_runtime_and_vehicle_is_acked_accepted() -> None:
    r = Rig()
    r.tlm("quad1")
    r.step()
    r.send(arm_cmd(1))
    assert not of(r.bridge.poll(r.t), "COMMAND_ACK")  # waiting for the vehicle's ack
    r.vehicle_acks("quad1", accepted=True)  # the runtime sent ARM; the vehicle accepts it
    out = r.bridge.poll(r.t)
    (ack,) = of(out, "COMMAND_ACK", 1)
    assert ack.command == mav.MAV_CMD_COMPONENT_ARM_DISARM
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    assert r.ui_results == []  # the bridge's answers are not the UI's


def test_arm_while_calibrating_is_refused_by_the_vehicle_with_the_reason() -> None:
    r = Rig()
    r.tlm("quad1", mode=VehicleMode.CALIBRATING, led_on=True, calibration_remaining_s=3.0)
    r.step()
    r.send(arm_cmd(1))
    r.vehicle_acks("quad1", accepted=False, reason=AckReason.CALIBRATING)
    out = r.bridge.poll(r.t)
    (ack,) = of(out, "COMMAND_ACK", 1)
    assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert "refused" in texts(out, 1) and "calibrat" in texts(out, 1).lower()


def test_arm_refused_by_the_runtime_is_denied_with_the_reason_in_statustext() -> None:
    r = Rig()
    r.tlm("quad1", mode=VehicleMode.ARMED, armed=True, pulses_us=(1100.0,) * 4)
    r.step()
    r.send(target(1, (0.0, 0.0, -1.0)))
    r.step({"quad1": (0.0, 0.0, 0.9), "quad2": (0.0, 1.5, 0.0)})
    r.bridge.poll(r.t)
    r.send(arm_cmd(1))  # in goto: arm from idle only
    out = r.bridge.poll(r.t)
    (ack,) = of(out, "COMMAND_ACK", 1)
    assert ack.result == mav.MAV_RESULT_DENIED
    assert "from idle only" in texts(out, 1)
    assert r.commands("quad1") == [] or all(c.kind is not CommandKind.ARM for c in r.commands())


def test_disarm_in_flight_is_denied_and_force_disarm_kills() -> None:
    r = Rig()
    r.tlm("quad1", mode=VehicleMode.ARMED, armed=True, pulses_us=(1100.0,) * 4)
    r.step()
    r.send(target(1, (0.0, 0.0, -1.0)))
    r.step({"quad1": (0.0, 0.0, 0.9), "quad2": (0.0, 1.5, 0.0)})
    r.commands()
    r.bridge.poll(r.t)
    r.send(arm_cmd(1, arm=False))
    out = r.bridge.poll(r.t)
    assert of(out, "COMMAND_ACK", 1)[0].result == mav.MAV_RESULT_DENIED
    assert "is flying" in texts(out, 1)
    r.send(arm_cmd(1, arm=False, param2=21196.0))  # MAVLink's forced disarm: a kill
    assert [c.kind for c in r.commands()] == [CommandKind.KILL]
    assert r.core.station("quad1").mode.value == "idle"


def test_a_target_outside_the_geofence_is_refused_with_the_reason() -> None:
    r = Rig()
    r.tlm("quad1", mode=VehicleMode.ARMED, armed=True, pulses_us=(1100.0,) * 4)
    r.step()
    r.send(target(1, (9.0, 0.0, -1.0)))
    out = r.bridge.poll(r.t)
    assert "refused" in texts(out, 1) and "outside the geofence" in texts(out, 1)
    assert r.core.station("quad1").mode.value == "idle"
    r.send(target(1, (0.0, 0.0, 1.0)))  # NED z = +1: one metre below the ground
    assert "below the ground" in texts(r.bridge.poll(r.t), 1)
    r.send(target(1, (1.0, -0.5, -1.2)))  # NED → ours: (1, 0.5, 1.2)
    st = r.core.station("quad1")
    assert st.mode.value == "goto" and tuple(st.pos_sp) == pytest.approx((1.0, 0.5, 1.2))
    assert "flying to" in texts(r.bridge.poll(r.t), 1)


def test_body_frame_target_is_an_offset_from_the_vehicle() -> None:
    r = Rig()
    r.tlm("quad2", mode=VehicleMode.ARMED, armed=True, pulses_us=(1100.0,) * 4)
    r.step({"quad1": (0.0, 0.0, 0.0), "quad2": (0.5, 1.5, 0.0)})
    r.send(target(2, (0.0, 0.0, -1.0), frame=mav.MAV_FRAME_BODY_NED))  # MAVProxy's `position`
    assert tuple(r.core.station("quad2").pos_sp) == pytest.approx((0.5, 1.5, 1.0))


def test_land_and_unsupported_commands() -> None:
    r = Rig()
    r.step()
    r.send(decoded(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_NAV_LAND, 0, *[0] * 7)))
    (ack,) = of(r.bridge.poll(r.t), "COMMAND_ACK", 1)
    assert ack.command == mav.MAV_CMD_NAV_LAND and ack.result == mav.MAV_RESULT_ACCEPTED
    r.send(decoded(mav.MAVLink_command_long_message(2, 1, mav.MAV_CMD_DO_SET_MODE, 0, *[0] * 7)))
    (ack,) = of(r.bridge.poll(r.t), "COMMAND_ACK", 2)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    r.send(decoded(mav.MAVLink_command_long_message(7, 1, mav.MAV_CMD_NAV_LAND, 0, *[0] * 7)))
    assert not of(r.bridge.poll(r.t), "COMMAND_ACK")  # system 7 is nobody here


def test_the_operators_kill_wins_over_mavlink_arming() -> None:
    r = Rig()
    r.tlm("quad1")
    r.step()
    r.operator(VehicleAction("quad1", "kill"))
    assert [c.kind for c in r.commands()] == [CommandKind.KILL]
    r.send(arm_cmd(1))  # a client tries to re-arm the killed vehicle
    out = r.bridge.poll(r.t)
    assert of(out, "COMMAND_ACK", 1)[0].result == mav.MAV_RESULT_DENIED
    assert "killed by the operator" in texts(out, 1)
    assert r.commands() == []  # nothing reached the vehicle
    r.send(arm_cmd(2))  # the other vehicle was not killed: its arm goes to the runtime
    assert [c.kind for c in r.commands("quad2")] == [CommandKind.ARM]
    r.operator(VehicleAction("quad1", "arm"))  # the operator re-arms: the latch is released
    r.commands()
    r.vehicle_acks("quad1", accepted=True)
    r.send(arm_cmd(1))
    assert [c.kind for c in r.commands()] == [CommandKind.ARM]


def test_events_become_statustext_from_the_vehicle_they_name_in_chunks() -> None:
    b = MavlinkBridge(["quad1", "quad2"])
    b.on_event(1.0, EventRecord(1.0, "error", "KILL quad2"))
    b.on_event(1.0, EventRecord(1.0, "info", "runtime: 20 Hz"))
    b.on_event(1.0, EventRecord(1.0, "warning", "refused: not for the client"))
    out = b.poll(1.0)
    (k,) = of(out, "STATUSTEXT", 2)
    assert k.text == "KILL quad2" and k.severity == mav.MAV_SEVERITY_ERROR
    assert [m.text for m in of(out, "STATUSTEXT", 1)] == ["runtime: 20 Hz"]
    long = "quad1: " + "x" * 120 + " (x -3…3 m)"
    chunks = statustext(mav.MAV_SEVERITY_WARNING, long, 7)
    assert len(chunks) == 3 and {c.id for c in chunks} == {7}
    assert [c.chunk_seq for c in chunks] == [0, 1, 2]
    joined = "".join(c.text if isinstance(c.text, str) else c.text.decode() for c in chunks)
    assert joined.endswith("(x -3..3 m)")  # ASCII on the wire


def test_system_status_of_a_lost_link_is_critical() -> None:
    r = Rig()
    r.tlm("quad1")
    r.step()
    r.core.on_link(r.t, "quad1", "lost", "EIO")
    r.step()
    v = r.bridge.view("quad1")
    assert v is not None and system_status(v) == mav.MAV_STATE_CRITICAL
