"""The ground station's per-vehicle high-level tick, pure.

    MocapFrame (t, position, yaw) ─► alpha-beta velocity (`observe`) ─► mode logic (`command`)
      ─► HighLevelController ─► Setpoint (IMU frame, thrust pulse)

Modes: IDLE, HOLD, GOTO (a fixed or moving set point), LAND, INTERCEPT (the interception law
3.25 toward another vehicle, ending in a docking descent) and COUPLED (the joint controller of a
coupled stack; the upper's station computes it for both, see `groundstation.fleet`). Optional,
per station (`StationConfig`): an integral trim (`control.trim`) and a downwash feed-forward
(`control.downwash`) from the other vehicles' tracks. Time and inputs are arguments; nothing
here reads a clock or a port. The real-time runtime and the lockstep simulator call the same code.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from groundstation.control.downwash import DownwashMap
from groundstation.control.frames import wrap_angle, yaw_body_to_imu
from groundstation.control.highlevel import HighLevelController, HLOutput, HLParams
from groundstation.control.intercept import Docking, InterceptParams
from groundstation.control.joint import JointOutput, JointParams, joint_outputs
from groundstation.control.schedule import GainSchedule, Scheduler
from groundstation.control.trim import Trim, TrimParams
from groundstation.estimation import AlphaBetaFilter, AlphaBetaParams
from groundstation.mocap import MocapFrame
from groundstation.protocol.messages import Command, CommandKind, Setpoint

BRAKE_MAX_M = 0.4  # farthest braking set point at coupling [m] (0.4 m/s target, kd/kp 1.5)


class StationError(ValueError):
    """A refused operator request; the message says what to change."""


class Mode(enum.Enum):
    IDLE = "idle"  # level, motors at idle pulse: the state in which the vehicle can be armed
    HOLD = "hold"  # hold the position where the mode was entered
    GOTO = "goto"  # fly to the operator's set point (optionally moving at a set velocity)
    LAND = "land"  # descend at a fixed rate to the ground, then idle
    INTERCEPT = "intercept"  # chase another vehicle and dock on it from above (3.25)
    COUPLED = "coupled"  # part of a coupled stack, flown by the joint controller


@dataclass(frozen=True)
class StationConfig:
    idle_pulse_us: float = 1100.0  # pulse sent in IDLE [µs]
    land_speed_m_s: float = 0.4  # descent rate of the landing reference [m/s]
    landed_height_m: float = 0.04  # below this (and slow) a landing is done [m]
    filter: AlphaBetaParams = field(default_factory=AlphaBetaParams)
    trim: TrimParams | None = None  # integral trim; None: the thesis's PD only
    downwash: DownwashMap | None = None  # thrust feed-forward under other vehicles; None: off


@dataclass(frozen=True)
class Track:
    """What the station knows of one vehicle this tick (estimates, inertial, SI)."""

    t: float
    pos: np.ndarray
    vel: np.ndarray
    yaw: float


@dataclass(frozen=True)
class StationTick:
    """What one tick decided, for the link and for the log."""

    t: float
    mode: Mode
    setpoint: Setpoint
    hl: HLOutput | None  # None in IDLE
    pos_est: tuple[float, float, float]
    vel_est: tuple[float, float, float]
    events: tuple[str, ...] = ()
    commands: tuple[Command, ...] = ()  # to send before the setpoint (e.g. KILL)


def _finite3(v: tuple[float, float, float] | np.ndarray, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise StationError(f"{name} must be three finite numbers, got {v!r}")
    return a


class VehicleStation:
    """High-level state of one vehicle: estimate, mode, set point, sequence numbers."""

    def __init__(self, name: str, hl_params: HLParams, config: StationConfig | None = None) -> None:
        self.name = name
        self.hl_params = hl_params
        self.controller = HighLevelController(hl_params)
        self.config = config or StationConfig()
        self.filter = AlphaBetaFilter(self.config.filter)
        self.trim = None if self.config.trim is None else Trim(self.config.trim)
        self.mode = Mode.IDLE
        self.pos_sp = np.zeros(3)  # the operator's set point (start of a moving one)
        self.vel_sp = np.zeros(3)
        self.reference_pos = np.zeros(3)  # what the controller tracked on the last tick
        self.yaw_sp = 0.0
        self.seq = 0
        self.track = Track(0.0, np.zeros(3), np.zeros(3), 0.0)
        self.scheduler: Scheduler | None = None
        self.docking: Docking | None = None
        self.target: str | None = None  # INTERCEPT: whom; COUPLED: the partner
        self.joint: JointParams | None = None  # COUPLED upper
        self.joint_out: JointOutput | None = None  # COUPLED: this tick's joint output
        self.upper_role = False
        self._pending: list[str] = []
        self._commands: list[Command] = []
        self._land_z: float | None = None
        self._land_t = 0.0
        self._last_yaw = 0.0
        self._t_ref: float | None = None
        self._sat = False

    # -- operator requests -------------------------------------------------------------
    def goto(
        self,
        position: tuple[float, float, float] | np.ndarray,
        yaw: float = 0.0,
        velocity: tuple[float, float, float] | np.ndarray | None = None,
        t_ref: float | None = None,
    ) -> None:
        """Fly to ``position``; with ``velocity`` [m/s] the set point moves from it from t_ref."""
        pos = _finite3(position, "position")
        vel = np.zeros(3) if velocity is None else _finite3(velocity, "velocity")
        if not math.isfinite(yaw):
            raise StationError(f"yaw must be finite, got {yaw!r}")
        if pos[2] < 0.0:
            raise StationError(f"altitude must be >= 0 m, got {pos[2]:.3f} m")
        if self.mode in (Mode.INTERCEPT, Mode.COUPLED) and not self.upper_role:
            raise StationError(f"{self.name} is {self.mode.value}; command the upper vehicle")
        self.pos_sp, self.vel_sp, self._t_ref = pos, vel, t_ref
        self.yaw_sp = wrap_angle(yaw)
        moving = "" if not vel.any() else f" moving at ({vel[0]:.2f}, {vel[1]:.2f}, {vel[2]:.2f})"
        why = f"goto ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m{moving}"
        if self.mode is Mode.COUPLED:
            self._pending.append(f"{self.name}: joint {why}")
            self._land_z = None
            return
        self._set_mode(Mode.GOTO, why)

    def hold(self) -> None:
        self.pos_sp = self.filter.pos.copy()
        self.vel_sp = np.zeros(3)
        self._set_mode(Mode.HOLD, "hold at current position")

    def land(self) -> None:
        self._land_z = None
        if self.mode is Mode.COUPLED:
            self._pending.append(f"{self.name}: joint land")
            self._land_t = -math.inf  # marks a joint landing
            return
        self._set_mode(Mode.LAND, "land")

    def idle(self) -> None:
        self._set_mode(Mode.IDLE, "idle")

    def intercept(
        self, t: float, target: str, params: InterceptParams, schedule: GainSchedule
    ) -> None:
        """Chase ``target`` with the interception law and dock on it from above."""
        self.target = target
        self.docking = Docking(params, t)
        self.scheduler = Scheduler(schedule, t)
        self.upper_role = True
        if self.trim is not None:
            self.trim.reset()
        self._set_mode(Mode.INTERCEPT, f"intercept {target}")

    def couple(
        self,
        t: float,
        partner: str,
        upper: bool,
        joint: JointParams,
        schedule: GainSchedule | None = None,
    ) -> None:
        """Become part of a coupled stack; the upper brakes to a stop, the lower follows.

        The stack may be moving (an interception); its first horizontal set point is the point
        at which the first joint gains ask for zero acceleration, ``p + v · kd/kp`` per axis, so
        the PD brakes it smoothly instead of yanking it back to where it was caught; vertically
        it holds the height at which it was caught.
        """
        self.target, self.upper_role, self.joint = partner, upper, joint
        self.docking = None
        self.joint_out = None
        self.scheduler = None if schedule is None else Scheduler(schedule, t)
        if self.trim is not None:
            self.trim.reset()
        g = schedule.stages[0].gains if schedule is not None else self.hl_params.gains
        ratio = np.divide(g.kd, g.kp, out=np.zeros(3), where=np.asarray(g.kp) > 0.0)
        ratio[2] = 0.0  # vertically: hold the height (a descending stack must not sink on)
        ahead = self.filter.vel * ratio
        n = float(np.linalg.norm(ahead))
        if n > BRAKE_MAX_M:  # the velocity estimate right after the impact can be inflated
            ahead *= BRAKE_MAX_M / n
        self.pos_sp = self.filter.pos + ahead
        self.vel_sp, self._t_ref = np.zeros(3), None
        self.yaw_sp = self._last_yaw
        role = "upper" if upper else ("lower, active" if joint.lower_active else "lower, passive")
        if not upper and not joint.lower_active:
            self._commands.append(Command(CommandKind.KILL))
        self._set_mode(Mode.COUPLED, f"coupled to {partner} as {role}")

    def _set_mode(self, mode: Mode, why: str) -> None:
        if mode != self.mode:
            self._pending.append(f"{self.name}: mode {self.mode.value} -> {mode.value} ({why})")
        else:
            self._pending.append(f"{self.name}: {why}")
        if mode in (Mode.IDLE, Mode.HOLD, Mode.GOTO, Mode.LAND):
            self.upper_role = False
            self.scheduler = None
        self.mode = mode

    def note(self, message: str) -> None:
        """Queue an event message for this tick's log."""
        self._pending.append(message)

    # -- the tick ------------------------------------------------------------------------
    def observe(self, t: float, frame: MocapFrame | None) -> Track:
        """Fold in the newest motion-capture frame (or predict without one)."""
        if frame is not None and frame.valid:
            pos, vel = self.filter.update(frame.t, np.asarray(frame.position))
            yaw = frame.yaw
        else:
            pos, vel = self.filter.predict(t)
            yaw = self._last_yaw
        self._last_yaw = yaw
        self.track = Track(t, pos, vel, yaw)
        return self.track

    def tick(
        self, t: float, frame: MocapFrame | None, peers: Mapping[str, Track] | None = None
    ) -> StationTick:
        """One high-level step at time t with the newest motion-capture frame (or none)."""
        self.observe(t, frame)
        return self.command(t, peers or {})

    def command(self, t: float, peers: Mapping[str, Track]) -> StationTick:
        """This tick's set point from the last observation and the other vehicles' tracks."""
        tr = self.track
        pos, vel, yaw = tr.pos, tr.vel, tr.yaw
        self.seq = (self.seq + 1) & 0xFFFF
        hl: HLOutput | None = None
        if self.mode is Mode.COUPLED:
            hl = self._coupled(t, peers)
        elif self.mode is not Mode.IDLE:
            hl = self._single(t, pos, vel, yaw, peers)
        if hl is None:
            self.reference_pos = self.pos_sp.copy()
            sp = Setpoint(
                roll=0.0,
                pitch=0.0,
                yaw=wrap_angle(yaw_body_to_imu(yaw)),
                thrust_us=self.config.idle_pulse_us,
                yaw_mocap=wrap_angle(yaw_body_to_imu(yaw)),
                seq=self.seq,
            )
        else:
            sp = self.controller.to_setpoint(hl, seq=self.seq)
        self._sat = hl is not None and hl.saturation.any
        events, commands = tuple(self._pending), tuple(self._commands)
        self._pending.clear()
        self._commands.clear()
        return StationTick(
            t=t,
            mode=self.mode,
            setpoint=sp,
            hl=hl,
            pos_est=(float(pos[0]), float(pos[1]), float(pos[2])),
            vel_est=(float(vel[0]), float(vel[1]), float(vel[2])),
            events=events,
            commands=commands,
        )

    def _trim(self, t: float, err: np.ndarray) -> np.ndarray | float:
        if self.trim is None:
            return 0.0
        ki = None if self.scheduler is None else self.scheduler.stage.trim_ki
        return self.trim.update(t, err, self._sat, ki)

    def _single(
        self, t: float, pos: np.ndarray, vel: np.ndarray, yaw: float, peers: Mapping[str, Track]
    ) -> HLOutput:
        params = self.hl_params
        if self.mode is Mode.INTERCEPT:
            target, vel_sp, yaw_sp = self._intercept_reference(t, pos, peers)
        else:
            target, vel_sp = self._reference(t, pos, vel)
            yaw_sp = self.yaw_sp
        if self.scheduler is not None:
            self._pending.extend(self.scheduler.update(t, float(np.linalg.norm(target - pos))))
            params = replace(params, gains=self.scheduler.gains)
        eta = self._downwash(peers)
        if eta < 1.0:
            params = replace(params, mass_kg=params.mass_kg / eta)
        self.reference_pos = target
        ff = self._trim(t, target - pos)
        if self.mode is Mode.INTERCEPT and self.docking is not None:
            ff = ff + self.docking.params.drag_ff_per_s * vel_sp
        return HighLevelController(params).compute(pos, vel, yaw, target, vel_sp, yaw_sp, ff)

    def _downwash(self, peers: Mapping[str, Track]) -> float:
        dw = self.config.downwash
        if dw is None:
            return 1.0
        eta = 1.0
        me = self.track.pos
        for name, tr in peers.items():
            if name != self.name:
                d = tr.pos - me
                eta *= dw.at(float(d[2]), float(np.hypot(d[0], d[1])))
        return eta

    def _intercept_reference(
        self, t: float, pos: np.ndarray, peers: Mapping[str, Track]
    ) -> tuple[np.ndarray, np.ndarray, float]:
        assert self.target is not None and self.docking is not None
        tgt = peers[self.target]
        p = self.docking.params
        tpos, tvel = tgt.pos, tgt.vel
        aim_now = tpos + np.array([*p.aim_lateral_m, p.linkage_offset_m + self.docking.h])
        err = aim_now - pos
        offset, rate, events = self.docking.aim(
            t, float(np.linalg.norm(err)), float(np.hypot(err[0], err[1]))
        )
        self._pending.extend(f"{self.name}: {e}" for e in events)
        return tpos + offset, tvel + np.array([0.0, 0.0, rate]), tgt.yaw + p.yaw_offset_rad

    def _coupled(self, t: float, peers: Mapping[str, Track]) -> HLOutput | None:
        joint = self.joint
        assert joint is not None and self.target is not None
        if not self.upper_role:
            out = self.joint_out
            return None if out is None else out.lower
        tr, lo = self.track, peers[self.target]
        target, vel_sp = self._reference(t, tr.pos, tr.vel)
        if self._land_t == -math.inf or self._land_z is not None:
            target, vel_sp = self._joint_land(t, tr.pos, tr.vel, joint.linkage_offset_m)
        self.reference_pos = target
        gains = self.hl_params.gains if self.scheduler is None else self.scheduler.gains
        if self.scheduler is not None:
            err = float(np.linalg.norm(target - tr.pos))
            self._pending.extend(self.scheduler.update(t, err))
        ff = self._trim(t, target - tr.pos)
        self.joint_out = joint_outputs(
            joint, gains, tr.pos, tr.vel, tr.yaw, lo.yaw, target, vel_sp, self.yaw_sp, ff
        )
        return self.joint_out.upper

    def _joint_land(
        self, t: float, pos: np.ndarray, vel: np.ndarray, floor: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Lower the stack until the lower vehicle sits on the ground (upper at ``floor``)."""
        cfg = self.config
        if self._land_z is None:
            self._land_z, self._land_t = float(pos[2]), t
            self.pos_sp = pos.copy()
        z_ref = max(floor, self._land_z - cfg.land_speed_m_s * (t - self._land_t))
        vz = -cfg.land_speed_m_s if z_ref > floor else 0.0
        if pos[2] < floor + cfg.landed_height_m and abs(vel[2]) < 0.2 and z_ref == floor:
            self._set_mode(Mode.IDLE, "stack landed")
        return np.array([self.pos_sp[0], self.pos_sp[1], z_ref]), np.array([0.0, 0.0, vz])

    def _reference(
        self, t: float, pos: np.ndarray, vel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.mode is not Mode.LAND:
            if self._t_ref is None or not self.vel_sp.any():
                return self.pos_sp, self.vel_sp
            return self.pos_sp + self.vel_sp * (t - self._t_ref), self.vel_sp
        cfg = self.config
        if self._land_z is None:
            self._land_z = float(pos[2])
            self._land_t = t
            self.pos_sp = pos.copy()
        z_ref = max(0.0, self._land_z - cfg.land_speed_m_s * (t - self._land_t))
        target = np.array([self.pos_sp[0], self.pos_sp[1], z_ref])
        vz = -cfg.land_speed_m_s if z_ref > 0.0 else 0.0
        if pos[2] < cfg.landed_height_m and abs(vel[2]) < 0.2 and z_ref == 0.0:
            self._set_mode(Mode.IDLE, "landed")
        return target, np.array([0.0, 0.0, vz])
