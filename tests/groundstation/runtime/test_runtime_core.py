"""StationCore, the runtime's pure decisions, driven with real v2 frames (the vehicle's side is
the protocol's own vehicle decoder and encoder) and explicit times."""

from __future__ import annotations

from dataclasses import replace

import pytest

from groundstation.bus import RequestResult, SetGains, SetTarget, StartScenario, VehicleAction
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol import v2
from groundstation.protocol.messages import (
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Heartbeat,
    ResetCause,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import vehicle_decoder
from groundstation.runtime.core import StationCore
from groundstation.runtime.settings import RuntimeSettings
from groundstation.runtime.vehicle import VehiclePort
from groundstation.station.config import default_vehicles

TLM = Telemetry(
    t=10.0,
    mode=VehicleMode.DISARMED,
    led_on=False,
    calibration_remaining_s=0.0,
    armed=False,
    failsafe=Failsafe.NONE,
    attitude=(0.0, 0.0, 0.0),
    rates=(0.0, 0.0, 0.0),
    pulses_us=(1000.0, 1000.0, 1000.0, 1000.0),
    loop_rate_hz=200.0,
    frames_good=0,
    frames_bad=0,
    bytes_skipped=0,
    last_seq=None,
    last_seq_t=None,
)


class Rig:
    """One or two vehicles' worth of StationCore with a vehicle-side decoder per link."""

    def __init__(self, n: int = 1, protocol: str = "v2") -> None:
        cfgs = default_vehicles(n)
        links = tuple(VehiclePort(c.name, f"loop://{c.name}", protocol) for c in cfgs)
        self.core = StationCore(cfgs, links, RuntimeSettings())
        self.dec = {c.name: vehicle_decoder() for c in cfgs}
        self.t = 0.0
        self.vt = 10.0  # vehicle clock
        for c in cfgs:
            self.core.on_link(0.0, c.name, "connected", "test")

    def out(self, name: str = "quad1") -> list[object]:
        return list(self.dec[name].feed(self.core.take_output(self.t, name)))

    def tlm(self, name: str = "quad1", **kw: object) -> None:
        self.vt += 0.1
        m = replace(TLM, t=self.vt, **kw)
        self.core.on_rx(self.t, name, v2.encode(m))

    def mocap(self, name: str = "quad1", pos: tuple[float, float, float] = (0, 0, 0)) -> None:
        self.core.on_mocap(self.t, name, MocapFrame(self.t, pos, 0.0))

    def step(self, dt: float = 0.05, name: str = "quad1", pos=(0.0, 0.0, 0.0)) -> list[object]:
        self.t += dt
        self.mocap(name, pos)
        self.core.tick(self.t)
        self.core.service(self.t)
        return self.out(name)

    def results(self) -> list[RequestResult]:
        return self.core.drain()[1]

    def armed(self, name: str = "quad1") -> None:
        self.tlm(name, mode=VehicleMode.ARMED, armed=True, pulses_us=(1100.0,) * 4)

    def ack(self, cmd: Command, accepted: bool = True, reason: AckReason = AckReason.NONE) -> None:
        self.core.on_rx(
            self.t, "quad1", v2.encode(CommandAck(cmd.kind, cmd.seq, accepted, "", reason))
        )


def setpoints(msgs: list[object]) -> list[Setpoint]:
    return [m for m in msgs if isinstance(m, Setpoint)]


def commands(msgs: list[object]) -> list[Command]:
    return [m for m in msgs if isinstance(m, Command)]


def test_idle_streams_idle_set_points_and_heartbeats() -> None:
    r = Rig()
    msgs = r.step()
    (sp,) = setpoints(msgs)
    assert sp.thrust_us == pytest.approx(1100.0) and sp.roll == 0.0
    assert any(isinstance(m, Heartbeat) for m in msgs)


def test_a_refused_set_point_sends_nothing_new_and_says_why() -> None:
    r = Rig()
    r.armed()
    r.step()
    r.core.handle(r.t, SetTarget("quad1", (0.0, 0.0, -1.0)))
    assert r.core.take_output(r.t, "quad1") == b""  # nothing sent on the request
    (res,) = r.results()
    assert not res.ok and "below the ground" in res.message
    (sp,) = setpoints(r.step())
    assert sp.thrust_us == pytest.approx(1100.0)  # still idle: nothing of it reached the wire
    assert r.core.station("quad1").mode.value == "idle"
    r.core.handle(r.t, SetTarget("quad1", (0.5, 0.0, 1.0)))
    (res,) = r.results()
    assert res.ok, res
    (sp,) = setpoints(r.step())
    assert sp.thrust_us > 1500.0  # climbing


@pytest.mark.parametrize(
    ("setup", "words"),
    [
        ("no_telemetry", "no telemetry"),
        ("disarmed", "not armed"),
        ("no_mocap", "no motion capture"),
        ("unknown", "no vehicle"),
    ],
)
def test_set_points_are_refused_without_the_means_to_fly_them(setup: str, words: str) -> None:
    r = Rig()
    if setup != "no_telemetry":
        if setup == "disarmed":
            r.tlm()
        else:
            r.armed()
    if setup != "no_mocap":
        r.mocap()
    name = "quad9" if setup == "unknown" else "quad1"
    r.core.handle(r.t, SetTarget(name, (0.0, 0.0, 1.0)))
    (res,) = r.results()
    assert not res.ok and words in res.message


def test_kill_goes_out_at_once_and_is_answered_when_acknowledged() -> None:
    r = Rig()
    r.armed()
    r.step()
    r.core.handle(r.t, SetTarget("quad1", (0.0, 0.0, 1.0)))
    r.step(pos=(0.0, 0.0, 0.8))
    r.core.drain()
    r.core.handle(r.t, VehicleAction("quad1", "kill"))
    (kill,) = commands(r.out())  # written before the next tick
    assert kill.kind is CommandKind.KILL
    assert r.core.station("quad1").mode.value == "idle"
    assert r.results() == []  # the answer waits for the vehicle
    r.ack(kill)
    (res,) = r.results()
    assert res.ok and "kill accepted" in res.message


def test_arm_refused_by_the_vehicle_carries_its_reason_and_countdown() -> None:
    r = Rig()
    r.tlm(mode=VehicleMode.CALIBRATING, led_on=True, calibration_remaining_s=3.2)
    r.step()
    r.core.handle(r.t, VehicleAction("quad1", "arm"))
    (arm,) = commands(r.out())
    r.ack(arm, accepted=False, reason=AckReason.CALIBRATING)
    (res,) = r.results()
    assert not res.ok and "calibrating" in res.message and "3.2 s left" in res.message


def test_an_unacknowledged_command_is_resent_then_given_up() -> None:
    r = Rig()
    r.tlm()
    r.step()
    r.core.handle(r.t, VehicleAction("quad1", "arm"))
    sent = commands(r.out())
    for _ in range(30):  # 1.5 s, never acknowledged
        sent += commands(r.step())
    assert len(sent) == 4 and len({c.seq for c in sent}) == 1  # same seq each time
    (res,) = r.results()
    assert not res.ok and "no acknowledgement of ARM after 4 tries" in res.message


def test_a_vehicle_that_disarms_itself_idles_its_station() -> None:
    r = Rig()
    r.armed()
    r.step()
    r.core.handle(r.t, SetTarget("quad1", (0.0, 0.0, 1.0)))
    r.step(pos=(0.0, 0.0, 0.5))
    r.core.drain()
    r.tlm(armed=False, mode=VehicleMode.DISARMED, failsafe=Failsafe.MOTORS_OFF)
    assert r.core.station("quad1").mode.value == "idle"
    events = [e.message for e in r.core.drain()[0]]
    assert any("failsafe MOTORS_OFF" in m for m in events)
    assert any("station idle" in m for m in events)
    (sp,) = setpoints(r.step())
    assert sp.thrust_us == pytest.approx(1100.0)  # idle pulse: it can be re-armed


def test_a_restarted_vehicle_is_noticed() -> None:
    r = Rig()
    r.tlm()
    r.tlm()
    r.vt = 0.0  # its clock starts again
    r.tlm(mode=VehicleMode.CALIBRATING, led_on=True, calibration_remaining_s=4.0)
    events = [e.message for e in r.core.drain()[0]]
    assert any("vehicle restarted" in m for m in events)


def test_a_watchdog_reset_is_told_once_per_connection_and_after_a_restart() -> None:
    r = Rig()
    r.core.drain()
    wd = ResetCause.WATCHDOG
    for _ in range(5):
        r.tlm(reset_cause=wd)
    events = [e for e in r.core.drain()[0] if "reset by" in e.message]
    assert [(e.level, e.message) for e in events] == [
        ("error", "quad1: vehicle reset by its watchdog (the firmware hung)")
    ]
    (v,) = r.core.snapshot(r.t, 0.0, 0.0).vehicles
    assert v.reset_cause == "WATCHDOG"
    # the link drops and comes back: the vehicle's state is unknown again, so told again
    r.core.on_link(r.t, "quad1", "lost", "unplugged")
    r.core.on_link(r.t, "quad1", "connected", "test")
    r.tlm(reset_cause=wd)
    r.tlm(reset_cause=wd)
    assert sum("watchdog" in e.message for e in r.core.drain()[0]) == 1
    # the vehicle restarts (its clock goes back) after a brown-out
    r.vt = 0.0
    r.tlm(reset_cause=ResetCause.BROWN_OUT)
    r.tlm(reset_cause=ResetCause.BROWN_OUT)
    msgs = [e.message for e in r.core.drain()[0]]
    assert sum("reset by" in m for m in msgs) == 1
    assert "quad1: vehicle reset by a brown-out (battery sag?)" in msgs


def test_a_power_on_boot_tells_nothing_and_shows_no_cause() -> None:
    r = Rig()
    r.core.drain()
    for _ in range(3):
        r.tlm()
    assert not any("reset by" in e.message for e in r.core.drain()[0])
    (v,) = r.core.snapshot(r.t, 0.0, 0.0).vehicles
    assert v.reset_cause == "POWER_ON"


@pytest.mark.parametrize("action", ["idle", "disarm"])
def test_idle_and_disarm_are_refused_in_flight(action: str) -> None:
    r = Rig()
    r.armed()
    r.step()
    r.core.handle(r.t, SetTarget("quad1", (0.0, 0.0, 1.0)))
    r.step(pos=(0.0, 0.0, 0.9))
    r.core.drain()
    r.core.handle(r.t, VehicleAction("quad1", action))
    (res,) = r.results()
    assert not res.ok and "is flying" in res.message and "land first, or kill" in res.message
    assert r.core.station("quad1").mode.value == "goto"


def test_stale_motion_capture_in_flight_stops_the_set_points() -> None:
    r = Rig()
    r.armed()
    r.step()
    r.core.handle(r.t, SetTarget("quad1", (0.0, 0.0, 1.0)))
    r.step(pos=(0.0, 0.0, 0.9))
    silent = []
    for _ in range(10):  # 0.5 s without motion capture
        r.t += 0.05
        r.core.tick(r.t)
        silent.append(setpoints(r.out()))
    assert silent[0] and not silent[-1]
    assert any("motion capture lost" in e.message for e in r.core.drain()[0])
    assert setpoints(r.step(pos=(0.0, 0.0, 0.9)))  # back
    assert any("set points resumed" in e.message for e in r.core.drain()[0])


def test_a_lost_link_fails_pending_commands_and_refuses_new_ones() -> None:
    r = Rig()
    r.tlm()
    r.step()
    r.core.handle(r.t, VehicleAction("quad1", "arm"))
    r.core.on_link(r.t, "quad1", "lost", "read failed: EIO")
    (res,) = r.results()
    assert not res.ok and "link lost" in res.message
    r.core.handle(r.t, VehicleAction("quad1", "kill"))
    (res,) = r.results()
    assert not res.ok and "failsafe stops the motors" in res.message
    r.core.tick(r.t + 0.05)
    assert r.core.take_output(r.t, "quad1") == b""


def test_star_actions_answer_once_for_every_vehicle() -> None:
    r = Rig(n=2)
    for n in ("quad1", "quad2"):
        r.tlm(n)
        r.mocap(n)
    r.core.handle(r.t, VehicleAction("*", "arm"))
    acks = []
    for n in ("quad1", "quad2"):
        (c,) = commands(r.out(n))
        acks.append((n, c))
    assert r.results() == []
    for n, c in acks:
        r.core.on_rx(r.t, n, v2.encode(CommandAck(c.kind, c.seq, True)))
    (res,) = r.results()
    assert res.ok and "quad1: arm accepted" in res.message and "quad2: arm accepted" in res.message


def test_gains_scenarios_and_snapshots() -> None:
    r = Rig()
    r.core.handle(r.t, SetGains("quad1", (3.0, 3.0, 3.0), (2.0, 2.0, 2.5)))
    r.core.handle(r.t, SetGains("quad1", (-1.0, 3.0, 3.0), (2.0, 2.0, 2.5)))
    r.core.handle(r.t, StartScenario("static-coupling"))
    r.core.handle(r.t, StartScenario("loop-the-loop"))
    ok, bad, scen, unknown = r.results()
    assert ok.ok and not bad.ok and "gains must be" in bad.message
    # no coupling pair configured: refused, saying how to get one
    assert not scen.ok and "needs a coupling pair" in scen.message and "--pair" in scen.message
    assert not unknown.ok and "live scenarios: static-coupling, intercept" in unknown.message
    assert r.core.gains()["quad1"]["kp"] == (3.0, 3.0, 3.0)
    # latency from echoed seqs: the vehicle applies set point N 30 ms after it was sent
    r.armed()
    for _ in range(40):
        sps = setpoints(r.step())
        r.vt += 0.0
        sp = sps[0]
        r.t += 0.03
        r.tlm(mode=VehicleMode.ARMED, armed=True, last_seq=sp.seq, last_seq_t=r.vt)
    snap = r.core.snapshot(r.t, 0.0001, 0.0005)
    (v,) = snap.vehicles
    assert v.link.state == "connected" and v.link.protocol == "v2"
    assert v.link.latency_p50_s is not None
    assert v.armed is True and v.failsafe == "NONE" and v.position == (0.0, 0.0, 0.0)
    assert v.link.tx_frames_per_s > 10 and v.link.budget_bytes_per_s == 1920.0
    assert snap.hl_period_error_p99_s == 0.0005 and snap.gains["quad1"]["kd"] == (2.0, 2.0, 2.5)


def test_v1_links_carry_set_points_only() -> None:
    r = Rig(protocol="v1")
    r.step()
    r.core.handle(r.t, VehicleAction("quad1", "arm"))
    (res,) = r.results()
    assert not res.ok and "v1 carries no commands" in res.message
    r.core.handle(r.t, VehicleAction("quad1", "kill"))
    (res,) = r.results()
    assert res.ok and "idle thrust" in res.message
    data = r.core.take_output(r.t, "quad1")
    assert data == b""
    r.core.tick(r.t + 0.05)
    data = r.core.take_output(r.t, "quad1")
    assert len(data) == 9 and data[-1] == 0xFF  # one thesis packet per tick


def test_data_ages_are_never_negative() -> None:
    """The loop takes the tick's time before the input that arrives during the tick, so a frame
    can be newer than the snapshot's time: it is 0 s old then, not -0.001 s (the demo showed
    "mocap -0.0 s")."""
    r = Rig()
    r.t = 1.0
    r.mocap()
    r.tlm()
    (v,) = r.core.snapshot(0.999, 0.0, 0.0).vehicles
    assert v.mocap_age_s == 0.0 and v.telemetry_age_s == 0.0
    (v,) = r.core.snapshot(1.25, 0.0, 0.0).vehicles
    assert v.mocap_age_s == pytest.approx(0.25) and v.telemetry_age_s == pytest.approx(0.25)
