"""Round trips of every message in both framings, field extremes, clamping, layouts and sizes."""

from __future__ import annotations

import itertools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation.protocol import v1, v2
from groundstation.protocol.codecs import V2Encoder, codec_for, ground_encoder, vehicle_encoder
from groundstation.protocol.crc import CRC_CHECK, crc16
from groundstation.protocol.errors import ProtocolError
from groundstation.protocol.messages import (
    ACK_REASON_TEXT,
    AckReason,
    Command,
    CommandAck,
    CommandKind,
    Failsafe,
    Heartbeat,
    Setpoint,
    Telemetry,
    VehicleMode,
)
from groundstation.protocol.parser import decode_frame, ground_decoder, vehicle_decoder

DEG = math.pi / 180.0
EPS = 1e-9


def wrap_diff(a: float, b: float) -> float:
    """|a − b| modulo 2π [rad]."""
    return abs(math.remainder(a - b, math.tau))


def clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


# Angles: ordinary values, huge ones (clamped/wrapped), and the exact boundaries.
boundary_deg = [-180.0, -179.995, -90.0, -20.5, -20.0, 0.0, 0.005, 20.0, 20.5, 90.0, 179.995, 180]
angles = st.one_of(
    st.floats(-20.0, 20.0),
    st.floats(-1e4, 1e4),
    st.sampled_from([d * DEG for d in boundary_deg]),
)
thrusts = st.one_of(
    st.floats(-1e9, 1e9),
    st.sampled_from([0.0, 499.95, 500.0, 999.5, 1000.0, 1279.0, 2000.0, 2000.4, 2500.0, 2600.0]),
)
seqs = st.integers(0, 2**20)


def v2_roundtrip(msg: object) -> object:
    frame = v2.encode(msg)  # type: ignore[arg-type]
    out = decode_frame(frame)
    assert v2.encode(out) == frame  # decode∘encode is a fixed point: no double rounding
    return out


# ----------------------------------------------------------------------------- setpoints
@settings(max_examples=400, deadline=None)
@given(angles, angles, angles, thrusts, angles, seqs)
def test_v2_setpoint_round_trip_within_resolution(
    roll: float, pitch: float, yaw: float, thrust: float, yaw_m: float, seq: int
) -> None:
    sp = Setpoint(roll, pitch, yaw, thrust, yaw_m, seq)
    out = v2_roundtrip(sp)
    assert isinstance(out, Setpoint)
    half = 0.005 * DEG + EPS  # 0.01° resolution
    lim = 90.0 * DEG
    assert abs(out.roll - clamp(roll, -lim, lim)) <= half
    assert abs(out.pitch - clamp(pitch, -lim, lim)) <= half
    assert wrap_diff(out.yaw, yaw) <= half and -math.pi <= out.yaw < math.pi
    assert wrap_diff(out.yaw_mocap, yaw_m) <= half
    assert abs(out.thrust_us - clamp(thrust, 500.0, 2500.0)) <= 0.05 + EPS  # 0.1 µs
    assert out.seq == seq & 0xFF


@settings(max_examples=400, deadline=None)
@given(angles, angles, angles, thrusts, angles, seqs)
def test_v1_setpoint_round_trip_within_resolution(
    roll: float, pitch: float, yaw: float, thrust: float, yaw_m: float, seq: int
) -> None:
    sp = Setpoint(roll, pitch, yaw, thrust, yaw_m, seq)
    frame = v1.encode_setpoint(sp)
    out = v1.decode_setpoint(frame)
    assert v1.encode_setpoint(out) == frame
    lim = 20.0 * DEG
    half = 0.5 * DEG + EPS  # 1° resolution
    assert abs(out.roll - clamp(roll, -lim, lim)) <= half
    assert abs(out.pitch - clamp(pitch, -lim, lim)) <= half
    assert wrap_diff(out.yaw, yaw) <= half and -math.pi <= out.yaw < math.pi
    assert wrap_diff(out.yaw_mocap, yaw_m) <= half
    assert abs(out.thrust_us - clamp(thrust, 1000.0, 2000.0)) <= 0.5
    assert out.seq == 0  # v1 carries none


@pytest.mark.parametrize(
    ("deg", "v1_deg", "v2_cdeg"),
    [
        (20.0, 20, 2000),
        (20.49, 20, 2049),
        (25.0, 20, 2500),  # v1 clamps at ±20°
        (-1.0, -1, -100),
        (89.999, 20, 9000),
        (90.0, 20, 9000),
        (135.0, 20, 9000),  # v2 clamps at ±90°
        (-1e6, -20, -9000),
        (0.5, 1, 50),  # round half up
        (-0.5, 0, -50),
    ],
)
def test_roll_pitch_clamp_and_rounding(deg: float, v1_deg: int, v2_cdeg: int) -> None:
    sp = Setpoint(deg * DEG, deg * DEG, 0.0, 1500.0, 0.0)
    assert v1.encode_setpoint(sp)[0:2] == bytes([v1_deg & 0xFF] * 2)
    frame = v2.encode(sp)
    assert int.from_bytes(frame[4:6], "little", signed=True) == v2_cdeg
    assert int.from_bytes(frame[6:8], "little", signed=True) == v2_cdeg


@pytest.mark.parametrize(
    ("deg", "v1_deg", "v2_cdeg"),
    [
        (180.0, -180, -18000),  # +180° wraps to −180°
        (-180.0, -180, -18000),
        (179.994, 180 - 360, 17999),
        (179.996, -180, -18000),  # rounds to 180.00, wraps
        (179.4, 179, 17940),
        (270.0, -90, -9000),
        (-450.0, -90, -9000),
        (3600.0 + 45.0, 45, 4500),
    ],
)
def test_yaw_wraps_to_half_open_range(deg: float, v1_deg: int, v2_cdeg: int) -> None:
    sp = Setpoint(0.0, 0.0, deg * DEG, 1500.0, deg * DEG)
    f1 = v1.encode_setpoint(sp)
    assert int.from_bytes(f1[2:4], "little", signed=True) == v1_deg
    assert int.from_bytes(f1[6:8], "little", signed=True) == v1_deg
    f2 = v2.encode(sp)
    assert int.from_bytes(f2[8:10], "little", signed=True) == v2_cdeg
    assert int.from_bytes(f2[12:14], "little", signed=True) == v2_cdeg


@pytest.mark.parametrize(
    ("thrust", "v1_us", "v2_dus"),
    [(-5.0, 1000, 5000), (999.4, 1000, 9994), (1279.0, 1279, 12790), (1500.04, 1500, 15000),
     (1500.05, 1500, 15001), (2000.6, 2000, 20006), (2500.0, 2000, 25000), (1e12, 2000, 25000)],
)  # fmt: skip
def test_thrust_clamp_and_resolution(thrust: float, v1_us: int, v2_dus: int) -> None:
    sp = Setpoint(0.0, 0.0, 0.0, thrust, 0.0)
    assert int.from_bytes(v1.encode_setpoint(sp)[4:6], "little") == v1_us
    assert int.from_bytes(v2.encode(sp)[10:12], "little") == v2_dus


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("field", ["roll", "pitch", "yaw", "thrust_us", "yaw_mocap"])
def test_non_finite_setpoint_fields_refuse_to_encode(field: str, bad: float) -> None:
    values = {"roll": 0.0, "pitch": 0.0, "yaw": 0.0, "thrust_us": 1500.0, "yaw_mocap": 0.0}
    values[field] = bad
    sp = Setpoint(**values)  # type: ignore[arg-type]
    for enc in (v1.encode_setpoint, v2.encode):
        with pytest.raises(ProtocolError, match=field):
            enc(sp)


def test_v1_layout_is_the_thesis_packet_little_endian() -> None:
    # roll −1°, pitch 2°, yaw −90°, thrust 1279 µs, mocap yaw 45°: four 0xFF bytes in one packet
    sp = Setpoint(-1 * DEG, 2 * DEG, -90 * DEG, 1279.0, 45 * DEG)
    frame = v1.encode_setpoint(sp)
    assert frame == bytes.fromhex("ff02a6ffff042d00ff")
    assert len(frame) == v1.FRAME_LEN == 9
    assert frame.count(0xFF) == 4  # the end byte is not unique: the framing is ambiguous


def crc_ccitt_false_bitwise(data: bytes) -> int:
    """Independent reference: MSB-first, poly 0x1021, init 0xFFFF."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


@given(st.binary(max_size=64))
def test_crc_is_ccitt_false(data: bytes) -> None:
    assert crc16(data) == crc_ccitt_false_bitwise(data)


def test_v2_golden_frames_for_the_c_port() -> None:
    sp = Setpoint(10 * DEG, -5.5 * DEG, 90 * DEG, 1520.5, -179.99 * DEG, seq=7)
    # sync len id seq | roll 1000 | pitch −550 | yaw 9000 | thrust 15205 | mocap −17999 | crc
    body = "0a0107" + "e803" + "dafd" + "2823" + "653b" + "b1b9"
    crc = crc_ccitt_false_bitwise(bytes.fromhex(body)).to_bytes(2, "little").hex()
    assert v2.encode(sp).hex() == "a5" + body + crc == "a50a0107e803dafd2823653bb1b95e3c"
    assert v2.encode(Command(CommandKind.ARM, 3)).hex() == "a50102030166d9"
    assert crc16(b"123456789") == CRC_CHECK == 0x29B1


def test_frame_sizes_and_header_distance() -> None:
    sizes = {m: v2.frame_len(m) for m in v2.MsgId}
    assert sizes == {
        v2.MsgId.SETPOINT: 16,  # the budget: at most 16
        v2.MsgId.COMMAND: 7,
        v2.MsgId.HEARTBEAT: 11,
        v2.MsgId.TELEMETRY: 46,
        v2.MsgId.ACK: 9,
    }
    for a, b in itertools.combinations(v2.PAYLOAD_LEN, 2):
        dist = bin(a ^ b).count("1") + bin(v2.PAYLOAD_LEN[a] ^ v2.PAYLOAD_LEN[b]).count("1")
        assert dist >= 4, (a, b)


# ----------------------------------------------------------------------------- other messages
@settings(max_examples=100, deadline=None)
@given(st.sampled_from(list(CommandKind)), seqs)
def test_command_round_trip(kind: CommandKind, seq: int) -> None:
    assert v2_roundtrip(Command(kind, seq)) == Command(kind, seq & 0xFF)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(list(CommandKind)), seqs, st.booleans(), st.sampled_from(list(AckReason)))
def test_ack_round_trip(kind: CommandKind, seq: int, accepted: bool, code: AckReason) -> None:
    out = v2_roundtrip(CommandAck(kind, seq, accepted, "free text", code))
    assert isinstance(out, CommandAck)
    assert (out.kind, out.seq, out.accepted, out.reason_code) == (kind, seq & 0xFF, accepted, code)


@pytest.mark.parametrize(
    ("reason", "code"),
    [
        ("", AckReason.NONE),
        ("calibrating: 12.3 s left; wait for the LED off", AckReason.CALIBRATING),
        ("already armed", AckReason.ALREADY_ARMED),
        ("thrust 1300 µs above the arming limit 1150 µs", AckReason.THRUST_TOO_HIGH),
        ("armed: disarm before calibrating", AckReason.ARMED),
        ("unknown command 9", AckReason.UNKNOWN_COMMAND),
        ("cosmic rays", AckReason.OTHER),
    ],
)  # fmt: skip
def test_ack_reason_text_is_classified(reason: str, code: AckReason) -> None:
    out = decode_frame(v2.encode(CommandAck(CommandKind.ARM, 1, False, reason)))
    assert isinstance(out, CommandAck) and out.reason_code is code
    assert out.reason == ACK_REASON_TEXT[code]


@settings(max_examples=200, deadline=None)
@given(st.floats(-10.0, 5e6), st.integers(0, 300), seqs)
def test_heartbeat_round_trip(uptime: float, version: int, seq: int) -> None:
    out = v2_roundtrip(Heartbeat(uptime, version, seq))
    assert isinstance(out, Heartbeat)
    expected = 0.0 if uptime <= 0 else math.floor(uptime * 1000 + 0.5) % 2**32 / 1000
    assert out.uptime_s == pytest.approx(expected, abs=1e-9)
    assert (out.protocol_version, out.seq) == (version & 0xFF, seq & 0xFF)


triples = st.tuples(angles, angles, angles)
rates = st.tuples(*[st.floats(-100.0, 100.0)] * 3)
pulses = st.tuples(*[st.floats(-100.0, 3000.0)] * 4)
counts = st.integers(0, 2**20)


@settings(max_examples=400, deadline=None)
@given(
    t=st.floats(0.0, 4.0e6),
    mode=st.sampled_from(list(VehicleMode)),
    led=st.booleans(),
    cal=st.floats(-1.0, 700.0),
    armed=st.booleans(),
    fs=st.sampled_from(list(Failsafe)),
    att=triples,
    w=rates,
    p=pulses,
    rate=st.floats(0.0, 7000.0),
    good=counts,
    bad=counts,
    skipped=counts,
    last=st.one_of(st.none(), seqs),
    age=st.floats(-1.0, 100.0),
    seq=seqs,
)
def test_telemetry_round_trip_within_resolution(
    t: float,
    mode: VehicleMode,
    led: bool,
    cal: float,
    armed: bool,
    fs: Failsafe,
    att: tuple[float, float, float],
    w: tuple[float, float, float],
    p: tuple[float, float, float, float],
    rate: float,
    good: int,
    bad: int,
    skipped: int,
    last: int | None,
    age: float,
    seq: int,
) -> None:
    tm = Telemetry(t, mode, led, cal, armed, fs, att, w, p, rate, good, bad, skipped, last,
                   None if last is None else t - age, seq)  # fmt: skip
    out = v2_roundtrip(tm)
    assert isinstance(out, Telemetry)
    assert abs(out.t - t) <= 0.0005 + EPS
    assert (out.mode, out.led_on, out.armed, out.failsafe) == (mode, led, armed, fs)
    assert abs(out.calibration_remaining_s - clamp(cal, 0.0, 655.35)) <= 0.005 + EPS
    half = 0.005 * DEG + EPS
    assert wrap_diff(out.attitude[0], att[0]) <= half
    assert abs(out.attitude[1] - clamp(att[1], -90 * DEG, 90 * DEG)) <= half
    assert wrap_diff(out.attitude[2], att[2]) <= half
    lim = 3276.7 * DEG
    for got, want in zip(out.rates, w, strict=True):
        assert abs(got - clamp(want, -lim, lim)) <= 0.05 * DEG + EPS
    for got, want in zip(out.pulses_us, p, strict=True):
        assert abs(got - clamp(want, 0.0, 2500.0)) <= 0.05 + EPS
    assert abs(out.loop_rate_hz - clamp(rate, 0.0, 6553.5)) <= 0.05 + EPS
    assert (out.frames_good, out.frames_bad, out.bytes_skipped) == (
        good & 0xFFFF,
        bad & 0xFFFF,
        skipped & 0xFFFF,
    )
    assert out.seq == seq & 0xFF
    if last is None:
        assert out.last_seq is None and out.last_seq_t is None
    else:
        assert out.last_seq == last & 0xFF
        assert out.last_seq_t is not None
        assert abs(out.last_seq_t - (t - clamp(age, 0.0, 65.535))) <= 0.001 + EPS


def idle_telemetry() -> Telemetry:
    return Telemetry(
        t=1.0,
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


def test_telemetry_refuses_other_than_four_pulses_and_non_finite() -> None:
    base = idle_telemetry()
    v2.encode(base)
    with pytest.raises(ProtocolError, match="4 motor pulses"):
        v2.encode(Telemetry(**{**base.__dict__, "pulses_us": (1100.0,) * 6}))
    with pytest.raises(ProtocolError, match="telemetry roll"):
        v2.encode(Telemetry(**{**base.__dict__, "attitude": (math.nan, 0.0, 0.0)}))


# ----------------------------------------------------------------------------- strict decoding
def test_strict_decoders_say_what_is_wrong() -> None:
    good1 = v1.encode_setpoint(Setpoint(0.0, 0.0, 0.0, 1500.0, 0.0))
    with pytest.raises(ProtocolError, match="9 bytes"):
        v1.decode_setpoint(good1[:-1])
    with pytest.raises(ProtocolError, match="end in 0xFF"):
        v1.decode_setpoint(good1[:-1] + b"\x00")
    with pytest.raises(ProtocolError, match="out of range"):
        v1.decode_setpoint(b"\x30" + good1[1:])  # roll 48°
    good2 = v2.encode(Setpoint(0.0, 0.0, 0.0, 1500.0, 0.0))
    with pytest.raises(ProtocolError, match="bad_crc"):
        decode_frame(good2[:-1] + bytes([good2[-1] ^ 1]))
    with pytest.raises(ProtocolError, match="incomplete"):
        decode_frame(good2[:-1])
    with pytest.raises(ProtocolError, match="outside a frame"):
        decode_frame(b"\x00" + good2)
    with pytest.raises(ProtocolError, match="implausible"):  # thrust 0.1 µs counts = 0
        decode_frame(v2.build_frame(v2.MsgId.SETPOINT, 0, bytes(10)))
    with pytest.raises(ProtocolError, match="unknown_id"):
        decode_frame(v2.build_frame(0x7E, 0, b"xyz"))


# ----------------------------------------------------------------------------- codecs
def test_codecs_per_protocol_and_side() -> None:
    c = codec_for("v1", "ground")
    assert c.decoder is None and isinstance(c.encoder, v1.V1Encoder)
    c = codec_for("v1", "vehicle")
    assert c.encoder is None and isinstance(c.decoder, v1.V1Decoder)
    assert isinstance(codec_for("v2", "ground").encoder, V2Encoder)
    with pytest.raises(ProtocolError, match="choose 'v1' or 'v2'"):
        codec_for("v3", "ground")
    with pytest.raises(ProtocolError, match="setpoints only"):
        v1.V1Encoder().encode(Command(CommandKind.ARM))
    with pytest.raises(ProtocolError, match="does not send Telemetry"):
        ground_encoder().encode(idle_telemetry())
    with pytest.raises(ProtocolError, match="does not send Setpoint"):
        vehicle_encoder().encode(Setpoint(0.0, 0.0, 0.0, 1500.0, 0.0))


def test_each_side_drops_the_other_sides_messages() -> None:
    sp = v2.encode(Setpoint(0.0, 0.0, 0.0, 1500.0, 0.0))
    hb = v2.encode(Heartbeat(1.0))
    g = ground_decoder()
    assert g.feed(sp + hb) == [Heartbeat(1.0)]
    assert g.counters.unexpected_id == 1
    v = vehicle_decoder()
    assert len(v.feed(sp + hb)) == 2 and v.counters.unexpected_id == 0
