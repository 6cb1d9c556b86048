"""The ground station's per-vehicle high-level tick, pure.

    MocapFrame (t, position, yaw) ─► alpha-beta velocity (`observe`) ─► mode logic (`command`)
      ─► HighLevelController ─► Setpoint (IMU frame, thrust pulse)

Modes: IDLE, HOLD, GOTO (a fixed or moving set point), LAND, INTERCEPT (the interception law
3.25 toward another vehicle, ending in a docking descent) and COUPLED (the joint controller of a
coupled stack; the upper's station computes it for both, see `groundstation.station.fleet`).
Optional,
per station (`StationConfig`): an integral trim (`control.trim`) and a downwash feed-forward
(`control.downwash`) from the other vehicles' tracks. Time and inputs are arguments; nothing
here reads a clock or a port. The real-time runtime and the lockstep simulator call the same code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from groundstation.control.frames import wrap_angle, yaw_body_to_imu
from groundstation.control.highlevel import HighLevelController, HLOutput, HLParams
from groundstation.control.intercept import Docking, InterceptParams
from groundstation.control.joint import JointOutput, JointParams, brake_setpoint, joint_outputs
from groundstation.control.pd import PDGains
from groundstation.control.schedule import GainSchedule, Scheduler
from groundstation.control.trim import Trim
from groundstation.mocap.frame import MocapFrame
from groundstation.protocol.messages import Command, CommandKind, Setpoint
from groundstation.station.errors import StationError
from groundstation.station.estimation import AlphaBetaFilter
from groundstation.station.types import (
    BRAKE_MAX_M,
    StationConfig,
    StationMode,
    StationTick,
    Track,
    finite3,
)


class VehicleStation:
    """High-level state of one vehicle: estimate, mode, set point, sequence numbers."""

    def __init__(self, name: str, hl_params: HLParams, config: StationConfig | None = None) -> None:
        self.name = name
        self.hl_params = hl_params
        self.controller = HighLevelController(hl_params)
        self.config = config or StationConfig()
        self.filter = AlphaBetaFilter(self.config.filter)
        self.trim = None if self.config.trim is None else Trim(self.config.trim)
        self.mode = StationMode.IDLE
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
        self._joint_landing = False
        self._last_yaw = 0.0
        self._t_ref: float | None = None
        self._sat = False

    @property
    def gains_in_force(self) -> PDGains:
        """The position gains flying now: the gain schedule's stage, else the station's own."""
        return self.hl_params.gains if self.scheduler is None else self.scheduler.gains

    # -- operator requests -------------------------------------------------------------
    def goto(
        self,
        position: tuple[float, float, float] | np.ndarray,
        yaw: float = 0.0,
        velocity: tuple[float, float, float] | np.ndarray | None = None,
        t_ref: float | None = None,
    ) -> None:
        """Fly to ``position``; with ``velocity`` [m/s] the set point moves from it from t_ref."""
        pos = finite3(position, "position")
        vel = np.zeros(3) if velocity is None else finite3(velocity, "velocity")
        if not math.isfinite(yaw):
            raise StationError(f"yaw must be finite, got {yaw!r}")
        if pos[2] < 0.0:
            raise StationError(f"altitude must be >= 0 m, got {pos[2]:.3f} m")
        if self.mode in (StationMode.INTERCEPT, StationMode.COUPLED) and not self.upper_role:
            raise StationError(f"{self.name} is {self.mode.value}; command the upper vehicle")
        self.pos_sp, self.vel_sp, self._t_ref = pos, vel, t_ref
        self.yaw_sp = wrap_angle(yaw)
        moving = "" if not vel.any() else f" moving at ({vel[0]:.2f}, {vel[1]:.2f}, {vel[2]:.2f})"
        why = f"goto ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m{moving}"
        if self.mode is StationMode.COUPLED:
            self._pending.append(f"{self.name}: joint {why}")
            self._land_z, self._joint_landing = None, False
            return
        self._set_mode(StationMode.GOTO, why)

    def hold(self) -> None:
        self.pos_sp = self.filter.pos.copy()
        self.vel_sp = np.zeros(3)
        self._set_mode(StationMode.HOLD, "hold at current position")

    def land(self) -> None:
        self._land_z = None
        if self.mode is StationMode.COUPLED:
            self._pending.append(f"{self.name}: joint land")
            self._joint_landing = True
            return
        self._set_mode(StationMode.LAND, "land")

    def idle(self) -> None:
        self._set_mode(StationMode.IDLE, "idle")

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
        self._set_mode(StationMode.INTERCEPT, f"intercept {target}")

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
        self.pos_sp = brake_setpoint(self.filter.pos, self.filter.vel, g, BRAKE_MAX_M)
        self.vel_sp, self._t_ref = np.zeros(3), None
        self.yaw_sp = self._last_yaw
        role = "upper" if upper else ("lower, active" if joint.lower_active else "lower, passive")
        if not upper and not joint.lower_active:
            self._commands.append(Command(CommandKind.KILL))
        self._set_mode(StationMode.COUPLED, f"coupled to {partner} as {role}")

    def _set_mode(self, mode: StationMode, why: str) -> None:
        if mode != self.mode:
            self._pending.append(f"{self.name}: mode {self.mode.value} -> {mode.value} ({why})")
        else:
            self._pending.append(f"{self.name}: {why}")
        if mode in (StationMode.IDLE, StationMode.HOLD, StationMode.GOTO, StationMode.LAND):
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
        if self.mode is StationMode.COUPLED:
            hl = self._coupled(t, peers)
        elif self.mode is not StationMode.IDLE:
            hl = self._single(t, pos, vel, yaw, peers)
        if hl is None:
            if self.mode is not StationMode.COUPLED:  # a coupled lower's reference is the upper's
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
        if self.mode is StationMode.INTERCEPT:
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
        if self.mode is StationMode.INTERCEPT and self.docking is not None:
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
        ref_pos, ref_vel, yaw, events = self.docking.reference(t, pos, tgt.pos, tgt.vel, tgt.yaw)
        self._pending.extend(f"{self.name}: {e}" for e in events)
        return ref_pos, ref_vel, yaw

    def _coupled(self, t: float, peers: Mapping[str, Track]) -> HLOutput | None:
        joint = self.joint
        assert joint is not None and self.target is not None
        if not self.upper_role:
            out = self.joint_out
            return None if out is None else out.lower
        tr, lo = self.track, peers[self.target]
        if self._joint_landing:
            floor = joint.linkage_offset_m
            target, vel_sp = self._landing(t, tr.pos, tr.vel, floor, "stack landed")
        else:
            target, vel_sp = self._reference(t, tr.pos, tr.vel)
        self.reference_pos = target
        gains = self.gains_in_force
        if self.scheduler is not None:
            err = float(np.linalg.norm(target - tr.pos))
            self._pending.extend(self.scheduler.update(t, err))
        ff = self._trim(t, target - tr.pos)
        self.joint_out = joint_outputs(
            joint, gains, tr.pos, tr.vel, tr.yaw, lo.yaw, target, vel_sp, self.yaw_sp, ff
        )
        return self.joint_out.upper

    def _reference(
        self, t: float, pos: np.ndarray, vel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.mode is StationMode.LAND:
            return self._landing(t, pos, vel, 0.0, "landed")
        if self._t_ref is None or not self.vel_sp.any():
            return self.pos_sp, self.vel_sp
        return self.pos_sp + self.vel_sp * (t - self._t_ref), self.vel_sp

    def _landing(
        self, t: float, pos: np.ndarray, vel: np.ndarray, floor: float, done: str
    ) -> tuple[np.ndarray, np.ndarray]:
        """Descend at the landing rate to ``floor`` (0, or the upper's height over a landed
        stack), then idle."""
        cfg = self.config
        if self._land_z is None:
            self._land_z, self._land_t = float(pos[2]), t
            self.pos_sp = pos.copy()
        z_ref = max(floor, self._land_z - cfg.land_speed_m_s * (t - self._land_t))
        vz = -cfg.land_speed_m_s if z_ref > floor else 0.0
        if pos[2] < floor + cfg.landed_height_m and abs(vel[2]) < 0.2 and z_ref == floor:
            self._set_mode(StationMode.IDLE, done)
        return np.array([self.pos_sp[0], self.pos_sp[1], z_ref]), np.array([0.0, 0.0, vz])
