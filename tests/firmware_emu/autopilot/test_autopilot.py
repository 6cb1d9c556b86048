"""Autopilot state machine: calibration, arming, failsafe, kill, the byte seam, output limits."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_emu.autopilot.autopilot import Autopilot
from firmware_emu.autopilot.errors import AutopilotError
from firmware_emu.autopilot.params import AutopilotParams, autopilot_params_for
from firmware_emu.autopilot.types import AutopilotMode, FailsafeStage
from firmware_emu.physics.imu import Imu, ImuParams, ImuSample
from firmware_emu.physics.vehicles import HORC250, LUUKKONEN2011
from groundstation.protocol.messages import Command, CommandAck, CommandKind, Setpoint

DEG = math.pi / 180.0
DT = 0.005
HOVER = HORC250.hover_pulse_us


def level(t: float, **kw: float) -> ImuSample:
    fields = {"roll": 0.0, "pitch": 0.0, "yaw": 0.0, "p": 0.0, "q": 0.0, "r": 0.0, **kw}
    return ImuSample(t=t, **fields)


def sp(thrust_us: float = 1100.0, roll=0.0, pitch=0.0, yaw=0.0, yaw_mocap=0.0, seq=0) -> Setpoint:
    return Setpoint(roll, pitch, yaw, thrust_us, yaw_mocap, seq)


def ready(delay: float = 0.1, **overrides: float) -> tuple[Autopilot, float]:
    """A calibrated, disarmed HORC250 autopilot on a level IMU; returns it and the time."""
    ap = Autopilot(autopilot_params_for(HORC250, calibration_delay_s=delay, **overrides))
    t = 0.0
    k = 0
    while ap.mode is AutopilotMode.CALIBRATING:
        t = k * DT
        ap.step(t, level(t))
        k += 1
    return ap, t


def armed(**overrides: float) -> tuple[Autopilot, float]:
    ap, t = ready(**overrides)
    ap.handle_setpoint(t, sp(1100.0))
    assert ap.handle_command(t, Command(CommandKind.ARM)).accepted
    return ap, t


# ---------------------------------------------------------------- calibration and arming
def test_led_on_and_arming_refused_until_calibration_completes() -> None:
    ap = Autopilot(autopilot_params_for(HORC250))  # default: 40 s delay + 1 s window
    ap.step(10.0, level(10.0))
    st0 = ap.status(10.0)
    assert st0.mode is AutopilotMode.CALIBRATING and st0.led_on and not st0.armed
    assert st0.calibration_remaining_s == pytest.approx(31.0)
    ack = ap.handle_command(10.0, Command(CommandKind.ARM, seq=7))
    assert not ack.accepted and ack.seq == 7
    assert "calibrating" in ack.reason and "31.0 s" in ack.reason
    t_done = None
    for k in range(2001, 8400):
        t = k * DT
        ap.step(t, level(t))
        if t_done is None and ap.mode is AutopilotMode.DISARMED:
            t_done = t
    assert t_done is not None and 41.0 <= t_done < 41.0 + DT + 1e-9
    assert not ap.status(t_done).led_on
    assert ap.calibration.samples == pytest.approx(200, abs=1)
    assert ap.handle_command(42.0, Command(CommandKind.ARM)).accepted
    assert ap.status(42.0).armed


def test_arming_refused_with_thrust_above_idle() -> None:
    ap, t = ready()
    ap.handle_setpoint(t, sp(1300.0))
    ack = ap.handle_command(t, Command(CommandKind.ARM))
    assert not ack.accepted and "thrust 1300" in ack.reason and "1150" in ack.reason
    assert ap.mode is AutopilotMode.DISARMED
    ap.handle_setpoint(t, sp(1151.0))
    assert not ap.handle_command(t, Command(CommandKind.ARM)).accepted
    ap.handle_setpoint(t, sp(1150.0))
    assert ap.handle_command(t, Command(CommandKind.ARM)).accepted
    assert ap.mode is AutopilotMode.ARMED


@pytest.mark.parametrize("seed", range(4))
def test_calibration_removes_the_settled_bias(seed: int) -> None:
    imu = Imu(ImuParams(), np.random.default_rng(seed))
    ap = Autopilot(autopilot_params_for(HORC250))
    truth = np.zeros(16)
    before, after, rates_after = [], [], []
    for k in range(int(45.0 / DT)):
        t = k * DT
        ap.step(t, imu.sample(t, truth))
        att = ap.status(t).attitude[:2]
        if 38.0 <= t < 40.0:
            before.append(att)
        elif t >= 42.0:
            after.append(att)
            rates_after.append(ap.status(t).rates)
    final = np.array(imu.final_bias)
    sigma = ImuParams().angle_noise_rad
    # Before calibration the estimate carries the bias (≥ 0.5° per axis) ...
    assert np.all(np.abs(np.mean(before, axis=0) - final) < 0.03 * DEG)
    assert np.all(np.abs(np.mean(before, axis=0)) >= 0.45 * DEG)
    # ... after it, the estimate is within noise of zero, and so are the gyro rates.
    after_a = np.array(after)
    assert np.all(np.abs(after_a.mean(axis=0)) < 0.05 * DEG)
    assert np.all(np.abs(after_a) < 5 * sigma)
    assert np.all(np.abs(np.mean(rates_after, axis=0)) < 0.002)
    assert np.allclose(ap.calibration.gyro_biases, imu.gyro_bias, atol=0.002)


def test_calibrating_before_the_bias_settles_leaves_an_offset() -> None:
    # The thesis's reason for the 40 s wait: a 5 s calibration bakes the transient in.
    worst = []
    for seed in range(5):
        imu = Imu(ImuParams(noise_enabled=False), np.random.default_rng(seed))
        ap = Autopilot(autopilot_params_for(HORC250, calibration_delay_s=5.0))
        for k in range(int(60.0 / DT)):
            t = k * DT
            ap.step(t, imu.sample(t, np.zeros(12)))
        worst.append(max(abs(a) for a in ap.status(t).attitude[:2]))
    assert min(worst) > 0.3 * DEG


def test_calibrate_command_restarts_calibration_only_when_disarmed() -> None:
    ap, t = armed()
    ack = ap.handle_command(t, Command(CommandKind.CALIBRATE))
    assert not ack.accepted and "disarm" in ack.reason
    ap.handle_command(t, Command(CommandKind.DISARM))
    assert ap.handle_command(t, Command(CommandKind.CALIBRATE)).accepted
    s = ap.status(t)
    assert s.mode is AutopilotMode.CALIBRATING and s.led_on
    assert s.calibration_remaining_s == pytest.approx(1.0)
    assert not ap.handle_command(t, Command(CommandKind.ARM)).accepted
    t1 = t
    while ap.mode is AutopilotMode.CALIBRATING:
        t1 += DT
        ap.step(t1, level(t1, roll=0.02))  # the surface is now tilted 0.02 rad
    assert t1 - t == pytest.approx(1.0, abs=DT + 1e-9)
    assert ap.calibration.angle_offsets[0] == pytest.approx(0.02)


# ---------------------------------------------------------------- failsafe and kill
def first_time(ap: Autopilot, t0: float, until: float, pred) -> float | None:
    t = t0
    while t < until:
        t += DT
        ap.step(t, level(t))
        if pred(ap):
            return t
    return None


def test_both_failsafe_stages_fire_at_their_times_after_the_last_setpoint() -> None:
    ap, t = armed()
    for k in range(1, 41):  # 2 s of setpoints at 20 Hz, stepping at 200 Hz
        for _ in range(10):
            t += DT
            ap.step(t, level(t))
        ap.handle_setpoint(t, sp(HOVER, seq=k))
    t_last = t
    assert ap.step(t, level(t)) == pytest.approx((HOVER,) * 4)
    t1 = first_time(ap, t, t + 3, lambda a: a.failsafe is FailsafeStage.LEVEL_DESCEND)
    assert t1 is not None and 0.5 - 1e-9 <= t1 - t_last < 0.5 + DT + 1e-9
    desc = ap.params.descent_pulse_us
    assert desc < HOVER
    assert ap.status(t1).pulses_us == pytest.approx((desc,) * 4)  # level IMU: all equal
    assert ap.status(t1).armed
    t2 = first_time(ap, t1, t + 3, lambda a: a.failsafe is FailsafeStage.MOTORS_OFF)
    assert t2 is not None and 2.0 - 1e-9 <= t2 - t_last < 2.0 + DT + 1e-9
    s = ap.status(t2)
    assert s.mode is AutopilotMode.DISARMED and not s.armed
    assert s.pulses_us == (1000.0,) * 4
    assert s.last_seq == 40 and s.last_seq_t == pytest.approx(t_last)
    # A setpoint does not re-arm; an ARM does, and clears the failsafe.
    ap.handle_setpoint(t2, sp(1100.0))
    assert ap.step(t2 + DT, level(t2 + DT)) == (1000.0,) * 4
    assert ap.handle_command(t2 + DT, Command(CommandKind.ARM)).accepted
    assert ap.status(t2 + DT).failsafe_stage is FailsafeStage.NONE


def test_new_setpoint_recovers_from_level_and_descend() -> None:
    ap, t = armed()
    ap.handle_setpoint(t, sp(HOVER, roll=5 * DEG))
    t1 = first_time(ap, t, t + 1, lambda a: a.failsafe is FailsafeStage.LEVEL_DESCEND)
    assert t1 is not None
    ap.handle_setpoint(t1, sp(HOVER))
    assert ap.status(t1).failsafe_stage is FailsafeStage.NONE
    out = ap.step(t1 + DT, level(t1 + DT))
    assert np.mean(out) == pytest.approx(HOVER)  # collective back (the I term still holds roll)
    # The timer restarts from the new setpoint.
    t2 = first_time(ap, t1, t1 + 1, lambda a: a.failsafe is FailsafeStage.LEVEL_DESCEND)
    assert t2 is not None and 0.5 - 1e-9 <= t2 - t1 < 0.5 + DT + 1e-9


def test_failsafe_counts_from_arming_and_never_adds_thrust() -> None:
    ap, t = ready()
    ap.handle_setpoint(t, sp(1100.0))  # an old idle setpoint ...
    t_arm = t + 10.0  # ... then arming much later
    assert ap.handle_command(t_arm, Command(CommandKind.ARM)).accepted
    t1 = first_time(ap, t_arm, t_arm + 3, lambda a: a.failsafe is FailsafeStage.LEVEL_DESCEND)
    assert t1 is not None and 0.5 <= t1 - t_arm < 0.5 + DT + 1e-9
    assert ap.status(t1).pulses_us == pytest.approx((1100.0,) * 4)  # idle, not the descent pulse
    t2 = first_time(ap, t1, t_arm + 3, lambda a: a.failsafe is FailsafeStage.MOTORS_OFF)
    assert t2 is not None and 2.0 - 1e-9 <= t2 - t_arm < 2.0 + DT + 1e-9


def test_failsafe_times_are_configurable() -> None:
    ap, t = armed(failsafe_descend_after_s=0.2, failsafe_off_after_s=0.6)
    t1 = first_time(ap, t, t + 2, lambda a: a.failsafe is FailsafeStage.LEVEL_DESCEND)
    t2 = first_time(ap, t, t + 2, lambda a: a.failsafe is FailsafeStage.MOTORS_OFF)
    assert t1 is not None and t1 - t == pytest.approx(0.2, abs=DT)
    assert t2 is not None and t2 - t == pytest.approx(0.6, abs=DT)


def test_kill_stops_motors_at_once() -> None:
    ap, t = armed()
    ap.handle_setpoint(t, sp(HOVER))
    ap.step(t + DT, level(t + DT, p=0.5))
    assert min(ap.status(t).pulses_us) > 1500
    ack = ap.handle_command(t + DT, Command(CommandKind.KILL, seq=3))
    assert ack == CommandAck(CommandKind.KILL, 3, True)
    s = ap.status(t + DT)  # before the next loop iteration
    assert s.pulses_us == (1000.0,) * 4 and not s.armed
    assert s.integrators_us == (0.0, 0.0, 0.0)
    assert ap.step(t + 2 * DT, level(t + 2 * DT)) == (1000.0,) * 4
    # Always accepted, even when already disarmed or calibrating.
    assert ap.handle_command(t, Command(CommandKind.KILL)).accepted
    fresh = Autopilot(autopilot_params_for(HORC250))
    assert fresh.handle_command(0.0, Command(CommandKind.KILL)).accepted


def test_disarmed_outputs_off_and_integrators_reset() -> None:
    ap, t = armed()
    ap.handle_setpoint(t, sp(HOVER, roll=20 * DEG))
    for _ in range(50):
        t += DT
        ap.step(t, level(t))
    assert ap.status(t).integrators_us[0] > 10.0
    assert ap.handle_command(t, Command(CommandKind.DISARM)).accepted
    assert ap.step(t + DT, level(t + DT)) == (1000.0,) * 4
    assert ap.status(t + DT).integrators_us == (0.0, 0.0, 0.0)


# ---------------------------------------------------------------- setpoints, estimate, mixer
def test_invalid_setpoints_are_counted_and_ignored() -> None:
    ap, _ = ready()
    ap.handle_setpoint(1.0, sp(1100.0, seq=5))
    for bad in (
        sp(1100.0, roll=math.nan, seq=6),
        sp(math.inf, seq=7),
        sp(2500.0, seq=8),
        sp(900.0, seq=9),
        sp(1100.0, yaw_mocap=-math.inf, seq=10),
    ):
        ap.handle_setpoint(2.0, bad)
    s = ap.status(2.0)
    assert (s.setpoints_accepted, s.setpoints_rejected) == (1, 5)
    assert (s.last_seq, s.last_seq_t) == (5, 1.0)


def test_yaw_estimate_is_mocap_yaw_propagated_by_the_gyro() -> None:
    ap, t = ready()
    ap.step(t + DT, level(t + DT, yaw=2.5))
    assert ap.status(t).attitude[2] == pytest.approx(2.5)  # no mocap yet: the IMU's own yaw
    t0 = t + DT
    ap.handle_setpoint(t0, sp(yaw_mocap=3.1))
    for k in range(1, 101):
        ap.step(t0 + k * DT, level(t0 + k * DT, yaw=-1.0, r=0.2))  # IMU yaw field now ignored
    assert ap.status(t0).attitude[2] == pytest.approx(3.2 - 2 * math.pi, abs=1e-9)  # wrapped


def test_mixer_signs_follow_the_imu_frame() -> None:
    # HORC250 plus layout: rotor 1 at +x, 2 at +y, 3 at −x, 4 at −y; spins (−1, +1, −1, +1).
    def pulses_for(**setpoint: float) -> Sequence[float]:
        ap, t = armed()
        ap.handle_setpoint(t, sp(HOVER, **setpoint))
        return ap.step(t + DT, level(t + DT))

    roll = pulses_for(roll=5 * DEG)  # IMU roll right-wing-down = body +φ: raise +y rotor
    assert roll[1] > HOVER > roll[3] and roll[0] == roll[2] == pytest.approx(HOVER)
    pitch = pulses_for(pitch=5 * DEG)  # IMU nose up = body −θ: raise the +x rotor
    assert pitch[0] > HOVER > pitch[2] and pitch[1] == pitch[3] == pytest.approx(HOVER)
    yaw = pulses_for(yaw=5 * DEG)  # IMU yaw clockwise from above: reaction torque along −z_b
    assert yaw[0] == yaw[2] > HOVER > yaw[1] == yaw[3]
    # Yaw error goes the short way round: setpoint π−0.05 seen from −π+0.05 is −0.1 rad.
    wrapped = pulses_for(yaw=math.pi - 0.05, yaw_mocap=-math.pi + 0.05)
    assert wrapped[1] > HOVER > wrapped[0]
    assert abs(wrapped[1] - HOVER) < abs(yaw[1] - HOVER) * 2.5


def test_tilt_setpoints_are_clamped() -> None:
    def roll_pulse(roll: float) -> float:
        ap, t = armed(rate_limit_rad_s=(100.0, 100.0, 100.0))
        ap.handle_setpoint(t, sp(1500.0, roll=roll))
        return ap.step(t + DT, level(t + DT))[1]

    assert roll_pulse(80 * DEG) == pytest.approx(roll_pulse(30 * DEG))
    assert roll_pulse(30 * DEG) > roll_pulse(20 * DEG)


# ---------------------------------------------------------------- saturation and anti-windup
def test_integrator_clamped_at_its_limit_when_unsaturated() -> None:
    ap, t = armed()
    ap.handle_setpoint(t, sp(1500.0, roll=30 * DEG))
    for _ in range(400):  # 2 s of an unreachable roll: the I term would grow without a clamp
        t += DT
        ap.step(t, level(t))
        ap.handle_setpoint(t, sp(1500.0, roll=30 * DEG))
    assert ap.status(t).integrators_us[0] == pytest.approx(ap.params.integrator_limit_us[0])


def test_no_integration_while_the_motors_saturate() -> None:
    ap, t = armed()
    ap.handle_setpoint(t, sp(1990.0, roll=30 * DEG))  # rotor 2 would need > 2000 µs
    for _ in range(400):
        t += DT
        out = ap.step(t, level(t))
        ap.handle_setpoint(t, sp(1990.0, roll=30 * DEG))
        assert max(out) == 2000.0
    assert ap.status(t).integrators_us[0] == 0.0
    # Out of saturation it integrates again.
    for _ in range(10):
        t += DT
        ap.handle_setpoint(t, sp(1500.0, roll=30 * DEG))
        ap.step(t, level(t, roll=40 * DEG))
    assert ap.status(t).integrators_us[0] < -1.0


finite = st.floats(min_value=-1e12, max_value=1e12, allow_nan=False, allow_infinity=False)
huge = st.floats(allow_nan=False, allow_infinity=False)
imu_st = st.tuples(huge, huge, huge, huge, huge, huge)
sp_st = st.tuples(finite, finite, huge, st.floats(1000.0, 2000.0), huge)


@settings(max_examples=150, deadline=None)
@given(
    cal=st.lists(imu_st, min_size=1, max_size=5),
    flight=st.lists(st.tuples(imu_st, sp_st), min_size=1, max_size=30),
    vehicle=st.sampled_from([HORC250, LUUKKONEN2011]),
)
def test_armed_pulses_always_within_limits_and_integrators_bounded(cal, flight, vehicle) -> None:
    params = autopilot_params_for(vehicle, calibration_delay_s=0.0, calibration_window_s=0.01)
    ap = Autopilot(params)
    t = 0.0
    for vals in cal:  # calibrate on arbitrary readings too
        ap.step(t, ImuSample(t, *vals))
        t += DT
    while ap.mode is AutopilotMode.CALIBRATING:
        ap.step(t, ImuSample(t, *cal[-1]))
        t += DT
    ap.handle_setpoint(t, sp(1100.0))
    assert ap.handle_command(t, Command(CommandKind.ARM)).accepted
    lim = np.array(params.integrator_limit_us)
    for vals, (r, p, y, thrust, ym) in flight:
        t += DT
        ap.handle_setpoint(t, Setpoint(r, p, y, thrust, ym))
        out = np.array(ap.step(t, ImuSample(t, *vals)))
        assert out.shape == (4,)
        assert np.all(np.isfinite(out))
        assert np.all(out >= 1100.0) and np.all(out <= 2000.0)
        integ = np.array(ap.status(t).integrators_us)
        assert np.all(np.abs(integ) <= lim + 1e-9)
        assert all(math.isfinite(a) for a in ap.status(t).attitude)


# ---------------------------------------------------------------- the byte seam
class LineDecoder:
    """Test decoder: lines 'S roll pitch yaw thrust yaw_mocap seq' or 'C KIND seq'; buffers."""

    def __init__(self) -> None:
        self.buf = b""

    def feed(self, data: bytes) -> list[object]:
        self.buf += data
        *lines, self.buf = self.buf.split(b"\n")
        out: list[object] = []
        for line in lines:
            f = line.decode().split()
            if f[0] == "S":
                out.append(Setpoint(*map(float, f[1:6]), seq=int(f[6])))
            elif f[0] == "C":
                out.append(Command(CommandKind[f[1]], int(f[2])))
            else:
                out.append(line)
        return out


class AckEncoder:
    def encode(self, message: CommandAck) -> bytes:
        return f"A {message.kind.name} {message.seq} {int(message.accepted)}\n".encode()


def test_feed_decodes_dispatches_and_returns_encoded_acks() -> None:
    params = autopilot_params_for(HORC250, calibration_delay_s=0.1)
    ap = Autopilot(params, decoder=LineDecoder(), encoder=AckEncoder())
    assert ap.feed(0.0, b"C ARM 1\nS 0 0 0 11") == [b"A ARM 1 0\n"]  # calibrating: refused
    assert ap.feed(0.0, b"00 0.5 2\nX junk\n") == []  # the split setpoint completes
    s = ap.status(0.0)
    assert (s.setpoints_accepted, s.last_seq, s.unknown_messages) == (1, 2, 1)
    t = 0.0
    while ap.mode is AutopilotMode.CALIBRATING:
        t += DT
        ap.step(t, level(t))
    assert ap.feed(t, b"C ARM 3\n") == [b"A ARM 3 1\n"]
    assert ap.mode is AutopilotMode.ARMED
    assert ap.feed(t, b"S 0 0 0 5000 0 4\nC KILL 5\n") == [b"A KILL 5 1\n"]
    s = ap.status(t)
    assert (s.setpoints_rejected, s.armed, s.last_seq) == (1, False, 2)


def test_feed_without_encoder_applies_commands_and_returns_nothing() -> None:
    ap = Autopilot(autopilot_params_for(HORC250), decoder=LineDecoder())
    assert ap.feed(0.0, b"S 0 0 0 1100 0 1\n") == []
    assert ap.status(0.0).last_seq == 1


def test_feed_without_decoder_raises_a_clear_error() -> None:
    ap = Autopilot(autopilot_params_for(HORC250))
    with pytest.raises(AutopilotError, match="needs a decoder"):
        ap.feed(0.0, b"\x00")


# ---------------------------------------------------------------- parameters
def test_params_for_vehicles_and_overrides() -> None:
    p = autopilot_params_for(HORC250)
    assert 15.0 <= p.rate_p_us[0] <= 22.0 and p.rate_p_us[0] == p.rate_p_us[1]
    assert 4.0 <= p.angle_p[0] <= 6.0
    assert 2.0 * p.rate_p_us[0] == pytest.approx(p.rate_i_us[0])
    assert p.mixer[1] == (1.0, 0.0, -1.0)
    assert HORC250.hover_pulse_us - 30 < p.descent_pulse_us < HORC250.hover_pulse_us
    assert (p.pulse_min_us, p.pulse_max_us, p.pulse_off_us) == (1100.0, 2000.0, 1000.0)
    assert (p.rate_hz, p.calibration_delay_s) == (200.0, 40.0)
    q = autopilot_params_for(LUUKKONEN2011, calibration_delay_s=5.0, angle_p=(1.0, 2.0, 3.0))
    assert q.calibration_delay_s == 5.0 and q.angle_p == (1.0, 2.0, 3.0)
    assert q.mixer[1] == (-1.0, 0.0, -1.0)  # Luukkonen rotor 2 sits at −y
    with pytest.raises(ValueError, match="mixer"):
        AutopilotParams(mixer=((1.0, 0.0),))
    with pytest.raises(ValueError, match="failsafe"):
        autopilot_params_for(HORC250, failsafe_descend_after_s=3.0)


def test_status_counts_loops() -> None:
    ap = Autopilot(autopilot_params_for(HORC250))
    for k in range(7):
        ap.step(k * DT, level(k * DT))
    assert ap.status(0.0).loop_count == 7
