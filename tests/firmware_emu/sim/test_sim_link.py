"""Set points through encoder → XBee link model → the twin's parser, and telemetry back."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.autopilot.types import AutopilotMode
from firmware_emu.link.setup import LinkSetup
from firmware_emu.physics.imu import ImuSample
from firmware_emu.physics.vehicles import HORC250
from firmware_emu.sim.link import LockstepLink
from groundstation.protocol.messages import Command, CommandAck, CommandKind, Setpoint, Telemetry

DT = 0.005
LEVEL = ImuSample(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _fly(setup: LinkSetup, seconds: float, seed: int = 0):  # type: ignore[no-untyped-def]
    ap = Autopilot(autopilot_params_for(HORC250, calibration_delay_s=0.5), t_boot=0.0)
    link = LockstepLink(ap, setup, np.random.default_rng(seed))
    got: list[CommandAck | Telemetry] = []
    seq = 0
    armed_sent = False
    for k in range(round(seconds / DT)):
        t = k * DT
        if k % 10 == 0:  # 20 Hz set points
            seq += 1
            link.send(t, Setpoint(math.radians(3.0), 0.0, 0.0, 1100.0, 0.0, seq=seq))
        if ap.mode is AutopilotMode.DISARMED and not armed_sent:
            link.send(t, Command(CommandKind.ARM, seq=1))
            armed_sent = True
        got += link.tick(t)
        ap.step(t, LEVEL)
    return ap, link, got


def test_node_to_node_delivers_setpoints_acks_and_telemetry() -> None:
    ap, link, got = _fly(LinkSetup("v2", "node-to-node"), 3.0)
    acks = [m for m in got if isinstance(m, CommandAck)]
    tlm = [m for m in got if isinstance(m, Telemetry)]
    assert len(acks) == 1 and acks[0].accepted
    assert ap.mode is AutopilotMode.ARMED
    assert 25 <= len(tlm) <= 31  # 10 Hz for 3 s
    # the set point arrived through the wire, quantised to 0.01°
    assert ap.status(3.0).last_seq == link.counters.setpoints_sent
    assert tlm[-1].last_seq is not None
    lat = np.array(link.counters.latencies_s)
    assert lat.size > 10
    assert 0.005 < np.median(lat) < 0.05  # a few ms of radio + serial time of a 16-byte frame


def test_broadcast_adds_about_a_second() -> None:
    _, link, _ = _fly(LinkSetup("v2", "broadcast"), 6.0)
    lat = np.array(link.counters.latencies_s)
    assert lat.size > 10
    assert 0.6 < np.median(lat) < 1.5


def test_v1_carries_setpoints_only_and_arms_out_of_band() -> None:
    ap, _link, got = _fly(LinkSetup("v1", "node-to-node"), 2.0)
    assert not [m for m in got if isinstance(m, Telemetry)]  # no downlink in the thesis format
    assert next(m for m in got if isinstance(m, CommandAck)).accepted
    s = ap.status(2.0)
    assert s.setpoints_accepted >= 35
    # whole degrees on the wire: 3° arrives exactly
    assert ap._setpoint is not None and ap._setpoint.roll == pytest.approx(math.radians(3.0))
