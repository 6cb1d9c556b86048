"""The firmware's logic as a pure state machine (THESIS-NOTES §6).

Modes: CALIBRATING (LED on) → DISARMED ⇄ ARMED. Link-loss failsafe while armed, counted from
the last valid setpoint (or from arming, whichever is later): after ``failsafe_descend_after_s``
"level and descend" (roll = pitch = 0, yaw held at its estimate when the stage began, collective
= min(descent pulse, last collective), so it never adds thrust), after ``failsafe_off_after_s``
motors off and disarmed (re-arm required). A new valid setpoint ends "level and descend".

Yaw (no magnetometer): the estimate is the motion-capture yaw of the latest setpoint propagated
by the calibrated gyros, ``ψ̇ = (sin φ q + cos φ r)/cos θ`` (the z gyro at level), since that
setpoint arrived; before the first setpoint it is the IMU's own drifting yaw.

Bytes enter through `Autopilot.feed`, which needs an injected decoder (`MessageDecoder`) and,
for replies, an encoder (`MessageEncoder`); the byte parser itself lives in the protocol package.
"""

from __future__ import annotations

import math

from firmware_emu.autopilot.calibration import Calibration
from firmware_emu.autopilot.control import AttitudeController, wrap_angle
from firmware_emu.autopilot.errors import AutopilotError
from firmware_emu.autopilot.params import AutopilotParams
from firmware_emu.autopilot.types import (
    AutopilotMode,
    AutopilotStatus,
    FailsafeStage,
    MessageDecoder,
    MessageEncoder,
)
from firmware_emu.physics.imu import ImuSample
from groundstation.protocol.messages import Command, CommandAck, CommandKind, Setpoint

# Time comparisons allow for the rounding of accumulated float seconds (t + dt + dt …): without
# it a deadline that falls exactly on a tick fires one tick late about half the time. The C
# firmware counts integer microseconds and has no such error (found by its differential test).
TIME_EPS_S = 1e-9
_HALF_PI = math.pi / 2


class Autopilot:
    """One vehicle's onboard controller. Every method takes the time ``t`` [s]."""

    def __init__(
        self,
        params: AutopilotParams,
        t_boot: float = 0.0,
        decoder: MessageDecoder | None = None,
        encoder: MessageEncoder | None = None,
    ) -> None:
        self.params = params
        self.t_boot = float(t_boot)
        self.decoder = decoder
        self.encoder = encoder
        self._ctrl = AttitudeController(params)
        self._off = tuple(params.pulse_off_us for _ in range(params.n_rotors))
        self.mode = AutopilotMode.CALIBRATING
        self.failsafe = FailsafeStage.NONE
        # calibration
        self.calibration = Calibration(
            self.t_boot + params.calibration_delay_s, params.calibration_window_s
        )
        # link
        self._setpoint: Setpoint | None = None
        self._t_valid: float | None = None
        self._accepted = 0
        self._rejected = 0
        self._unknown = 0
        # flight
        self._t_armed = -math.inf
        self._hold_yaw = 0.0
        self._fs_thrust = params.pulse_min_us
        self._yaw = 0.0
        self._yaw_t: float | None = None  # None until a setpoint brings a mocap yaw
        self._att = (0.0, 0.0, 0.0)
        self._rates = (0.0, 0.0, 0.0)
        self._pulses = self._off
        self._t_prev: float | None = None
        self._loops = 0
        # per-tick constants of the loop (params is frozen)
        self._dt = params.dt
        self._dt_max = 5.0 * params.dt
        self._gyro_range = params.gyro_range_rad_s

    # ----------------------------------------------------------------- messages
    def handle_setpoint(self, t: float, sp: Setpoint) -> None:
        """Accept a valid setpoint (finite, thrust in range) or count and ignore it."""
        pr = self.params
        try:
            values = [float(v) for v in (sp.roll, sp.pitch, sp.yaw, sp.thrust_us, sp.yaw_mocap)]
        except (TypeError, ValueError):
            values = [math.nan]
        ok = all(math.isfinite(v) for v in values)
        if not ok or not pr.setpoint_thrust_min_us <= sp.thrust_us <= pr.setpoint_thrust_max_us:
            self._rejected += 1
            return
        self._accepted += 1
        self._setpoint = sp
        self._t_valid = t
        self._yaw = wrap_angle(float(sp.yaw_mocap))
        self._yaw_t = t
        if self.failsafe is FailsafeStage.LEVEL_DESCEND:
            self.failsafe = FailsafeStage.NONE

    def handle_command(self, t: float, cmd: Command) -> CommandAck:
        """Apply ARM / DISARM / CALIBRATE / KILL; the ack says whether and why not."""
        kind = cmd.kind
        if kind is CommandKind.ARM:
            return self._arm(t, cmd)
        if kind is CommandKind.DISARM or kind is CommandKind.KILL:
            if self.mode is AutopilotMode.ARMED:
                self.mode = AutopilotMode.DISARMED
            if self.failsafe is FailsafeStage.LEVEL_DESCEND:
                self.failsafe = FailsafeStage.NONE
            self._ctrl.reset()
            self._pulses = self._off
            return CommandAck(kind, cmd.seq, True)
        if kind is CommandKind.CALIBRATE:
            if self.mode is AutopilotMode.ARMED:
                return CommandAck(kind, cmd.seq, False, "armed: disarm before calibrating")
            self.mode = AutopilotMode.CALIBRATING
            self.calibration.restart(max(t, self.t_boot + self.params.calibration_delay_s))
            return CommandAck(kind, cmd.seq, True)
        return CommandAck(kind, cmd.seq, False, f"unknown command {kind!r}")

    def _arm(self, t: float, cmd: Command) -> CommandAck:
        pr = self.params
        if self.mode is AutopilotMode.CALIBRATING:
            left = self._calibration_remaining(t)
            return CommandAck(
                cmd.kind, cmd.seq, False, f"calibrating: {left:.1f} s left; wait for the LED off"
            )
        if self.mode is AutopilotMode.ARMED:
            return CommandAck(cmd.kind, cmd.seq, True, "already armed")
        sp = self._setpoint
        if sp is not None and sp.thrust_us > pr.arm_thrust_max_us:
            return CommandAck(
                cmd.kind,
                cmd.seq,
                False,
                f"thrust {sp.thrust_us:.0f} µs above the arming limit "
                f"{pr.arm_thrust_max_us:.0f} µs; send idle thrust first",
            )
        self.mode = AutopilotMode.ARMED
        self.failsafe = FailsafeStage.NONE
        self._t_armed = t
        self._hold_yaw = self._att[2]
        self._ctrl.reset()
        return CommandAck(cmd.kind, cmd.seq, True)

    def feed(self, t: float, data: bytes) -> list[bytes]:
        """Decode received bytes, dispatch each message, return the encoded replies (acks)."""
        if self.decoder is None:
            raise AutopilotError(
                "Autopilot.feed needs a decoder: construct Autopilot(..., decoder=...) with an "
                "object whose feed(data: bytes) returns decoded messages"
            )
        replies: list[bytes] = []
        for msg in self.decoder.feed(data):
            if isinstance(msg, Setpoint):
                self.handle_setpoint(t, msg)
            elif isinstance(msg, Command):
                ack = self.handle_command(t, msg)
                if self.encoder is not None:
                    replies.append(self.encoder.encode(ack))
            else:
                self._unknown += 1
        return replies

    # ----------------------------------------------------------------- loop
    def step(self, t: float, imu: ImuSample) -> tuple[float, ...]:
        """One control-loop iteration at time ``t``; returns the per-motor ESC pulses [µs]."""
        pr = self.params
        t_prev = self._t_prev
        dt = self._dt if t_prev is None else _clip(t - t_prev, 0.0, self._dt_max)
        self._t_prev = t
        self._loops += 1
        g = self._gyro_range
        raw_roll = wrap_angle(_finite(imu.roll))
        raw_pitch = _reading(imu.pitch, _HALF_PI)
        raw_p = _reading(imu.p, g)
        raw_q = _reading(imu.q, g)
        raw_r = _reading(imu.r, g)
        cal = self.calibration
        if self.mode is AutopilotMode.CALIBRATING and cal.add(
            t, (raw_roll, raw_pitch, raw_p, raw_q, raw_r)
        ):
            self.mode = AutopilotMode.DISARMED
        off = cal.angle_offsets
        gb = cal.gyro_biases
        roll = raw_roll - off[0]
        pitch = raw_pitch - off[1]
        rates = (raw_p - gb[0], raw_q - gb[1], raw_r - gb[2])
        if self._yaw_t is None:
            self._yaw = wrap_angle(_finite(imu.yaw))
        else:
            cos_pitch = math.cos(pitch)
            yaw_rate = (math.sin(roll) * rates[1] + math.cos(roll) * rates[2]) / (
                0.1 if cos_pitch < 0.1 else cos_pitch
            )
            since = t - self._yaw_t
            self._yaw = wrap_angle(self._yaw + yaw_rate * (0.0 if since < 0.0 else since))
            self._yaw_t = t
        self._att = (roll, pitch, self._yaw)
        self._rates = rates
        if self.mode is AutopilotMode.ARMED:
            self._update_failsafe(t)
        if self.mode is not AutopilotMode.ARMED:
            self._ctrl.reset()
            self._pulses = self._off
            return self._pulses
        sp = self._setpoint
        att_sp: tuple[float, float, float]
        if self.failsafe is FailsafeStage.LEVEL_DESCEND:
            att_sp = (0.0, 0.0, self._hold_yaw)
            thrust = self._fs_thrust
        elif sp is None:
            att_sp = (0.0, 0.0, self._hold_yaw)
            thrust = pr.pulse_min_us
        else:
            lim = pr.tilt_limit_rad
            att_sp = (_clip(sp.roll, -lim, lim), _clip(sp.pitch, -lim, lim), sp.yaw)
            thrust = float(sp.thrust_us)
        self._pulses = self._ctrl.update(att_sp, self._att, rates, thrust, dt)
        return self._pulses

    def _update_failsafe(self, t: float) -> None:
        pr = self.params
        ref = self._t_armed if self._t_valid is None else max(self._t_valid, self._t_armed)
        silent = t - ref
        if silent >= pr.failsafe_off_after_s - TIME_EPS_S:
            self.failsafe = FailsafeStage.MOTORS_OFF
            self.mode = AutopilotMode.DISARMED
        elif silent >= pr.failsafe_descend_after_s - TIME_EPS_S:
            if self.failsafe is not FailsafeStage.LEVEL_DESCEND:
                self.failsafe = FailsafeStage.LEVEL_DESCEND
                self._hold_yaw = self._yaw
                last = pr.pulse_min_us if self._setpoint is None else self._setpoint.thrust_us
                self._fs_thrust = min(pr.descent_pulse_us, float(last))
        else:
            self.failsafe = FailsafeStage.NONE

    # ----------------------------------------------------------------- status
    def _calibration_remaining(self, t: float) -> float:
        if self.mode is not AutopilotMode.CALIBRATING:
            return 0.0
        return self.calibration.remaining(t)

    def status(self, t: float) -> AutopilotStatus:
        """Snapshot at time ``t`` (only the calibration countdown depends on ``t``)."""
        i = self._ctrl.integrators_us
        sp_seq = None if self._setpoint is None else self._setpoint.seq
        return AutopilotStatus(
            mode=self.mode,
            led_on=self.mode is AutopilotMode.CALIBRATING,
            calibration_remaining_s=self._calibration_remaining(t),
            armed=self.mode is AutopilotMode.ARMED,
            failsafe_stage=self.failsafe,
            attitude=self._att,
            rates=self._rates,
            pulses_us=self._pulses,
            integrators_us=(float(i[0]), float(i[1]), float(i[2])),
            last_seq=sp_seq,
            last_seq_t=self._t_valid,
            setpoints_accepted=self._accepted,
            setpoints_rejected=self._rejected,
            unknown_messages=self._unknown,
            loop_count=self._loops,
        )


def _finite(x: float) -> float:
    """``x`` as float, non-finite readings replaced by 0."""
    v = float(x)
    return v if math.isfinite(v) else 0.0


def _reading(x: float, limit: float) -> float:
    """A sensor reading as the loop takes it: ``min(max(_finite(x), -limit), limit)``."""
    v = float(x)
    if not math.isfinite(v):
        return 0.0
    return -limit if v < -limit else (limit if v > limit else v)


def _clip(x: float, lo: float, hi: float) -> float:
    """``min(max(x, lo), hi)`` for ``lo < hi``: the same value (a NaN passes through, as there),
    without two builtin calls (pinned in tests/firmware_emu/autopilot/test_autopilot_clip.py)."""
    return lo if x < lo else (hi if x > hi else x)
