"""The protocol against the real autopilot core: its byte seam, its acks and its status."""

from __future__ import annotations

import math

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.params import autopilot_params_for
from firmware_emu.autopilot.types import (
    AutopilotMode,
    FailsafeStage,
    MessageDecoder,
    MessageEncoder,
)
from firmware_emu.physics.imu import ImuSample
from firmware_emu.physics.vehicles import HORC250
from groundstation.protocol import v1, v2
from groundstation.protocol.codecs import codec_for, ground_encoder, vehicle_encoder
from groundstation.protocol.messages import (
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import ground_decoder, vehicle_decoder
from groundstation.protocol.telemetry import TelemetryBuilder

DT = 0.005


def level(t: float) -> ImuSample:
    return ImuSample(t=t, roll=0.0, pitch=0.0, yaw=0.0, p=0.0, q=0.0, r=0.0)


def test_decoders_and_encoders_satisfy_the_autopilot_seam() -> None:
    dec: MessageDecoder = vehicle_decoder()
    enc: MessageEncoder = vehicle_encoder()
    dec1: MessageDecoder = v1.V1Decoder()
    assert dec and enc and dec1


def test_arm_refused_while_calibrating_then_accepted_over_v2_bytes() -> None:
    up, down = ground_encoder(), ground_decoder()
    dec = vehicle_decoder()
    ap = Autopilot(
        autopilot_params_for(HORC250, calibration_delay_s=0.2),
        decoder=dec,
        encoder=vehicle_encoder(),
    )
    tb = TelemetryBuilder()
    t = 0.0
    ap.step(t, level(t))
    replies = ap.feed(t, up.encode(Command(CommandKind.ARM, 1)))
    (ack,) = [m for r in replies for m in down.feed(r)]
    assert isinstance(ack, CommandAck)
    assert (ack.accepted, ack.seq, ack.reason_code) == (False, 1, AckReason.CALIBRATING)
    (tm,) = down.feed(v2.encode(tb.build(t, ap.status(t), dec.counters)))
    assert isinstance(tm, Telemetry)
    assert tm.mode is VehicleMode.CALIBRATING and tm.led_on
    assert 1.0 < tm.calibration_remaining_s <= 1.2 + 0.01  # 0.2 s delay + 1 s window
    for k in range(1, 400):  # 2 s of loop at 200 Hz
        t = k * DT
        ap.step(t, level(t))
    ap.feed(t, up.encode(Setpoint(0.0, 0.0, 0.0, 1100.0, 0.3, seq=258)))
    replies = ap.feed(t, up.encode(Command(CommandKind.ARM, 2)))
    (ack,) = [m for r in replies for m in down.feed(r)]
    assert isinstance(ack, CommandAck) and ack.accepted and ack.seq == 2
    t += DT
    ap.step(t, level(t))
    t += 0.5
    ap.step(t, level(t))
    (tm,) = down.feed(v2.encode(tb.build(t, ap.status(t), dec.counters)))
    assert isinstance(tm, Telemetry)
    assert tm.armed and tm.mode is VehicleMode.ARMED and not tm.led_on
    assert tm.failsafe is Failsafe.LEVEL_DESCEND  # 0.505 s since the setpoint
    assert ap.failsafe is FailsafeStage.LEVEL_DESCEND and ap.mode is AutopilotMode.ARMED
    assert tm.last_seq == 258 & 0xFF
    assert tm.last_seq_t is not None and abs(tm.last_seq_t - (t - 0.505)) <= 0.002
    assert abs(tm.attitude[2] - 0.3) < 1e-3  # mocap yaw adopted, carried at 0.01°
    assert tm.frames_good == 3 and tm.frames_bad == 0
    assert math.isclose(tm.loop_rate_hz, 401 / 2.5, abs_tol=0.05)  # 401 loops in 2.5 s


def test_garbage_on_the_link_shows_in_telemetry_counters() -> None:
    dec = vehicle_decoder()
    ap = Autopilot(autopilot_params_for(HORC250, calibration_delay_s=0.0), decoder=dec)
    good = v2.encode(Setpoint(0.0, 0.0, 0.0, 1100.0, 0.0, seq=5))
    bad = bytearray(good)
    bad[7] ^= 0x10
    ap.feed(0.0, b"\x00\x13garbage" + bytes(bad) + good)
    tm = TelemetryBuilder().build(0.0, ap.status(0.0), dec.counters)
    assert tm.frames_good == 1 and tm.frames_bad == 1 and tm.bytes_skipped >= 9
    assert ap.status(0.0).setpoints_accepted == 1


def test_v1_setpoints_reach_the_autopilot_in_degrees() -> None:
    codec = codec_for("v1", "vehicle")
    assert codec.decoder is not None and codec.encoder is None
    ap = Autopilot(autopilot_params_for(HORC250), decoder=codec.decoder)
    enc = codec_for("v1", "ground").encoder
    assert enc is not None
    sp = Setpoint(math.radians(-1.0), math.radians(25.0), math.radians(-90.0), 1279.0, 0.5)
    frame = enc.encode(sp)
    assert ap.feed(0.0, frame) == []  # v1: no replies
    st = ap.status(0.0)
    assert st.setpoints_accepted == 1 and st.last_seq == 0
    (applied,) = v1.V1Decoder().feed(frame)
    assert math.degrees(applied.roll) == -1.0 and round(math.degrees(applied.pitch)) == 20
    assert applied.thrust_us == 1279.0 and round(math.degrees(applied.yaw)) == -90
