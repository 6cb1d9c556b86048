"""A live coupling scenario in progress, pure: the operator starts it, `step(t)` runs it.

    start ─► (intercept: the lower's set point moves off) ─► chaser_delay ─► interception
      ─► coupling detected from motion capture (`Fleet`) ─► after-coupling actions ─► done

It ends early ("aborted") if the operator takes the upper out of the interception (hold, land,
kill), if either vehicle goes idle, or if nothing couples within the scenario's timeout; then
whoever still flies holds where it is. The lockstep runner (`firmware_emu.sim.runner`) uses
`after_coupling` too, so both fly the same post-capture actions.
"""

from __future__ import annotations

import math

import numpy as np

from groundstation.bus import ScheduleView
from groundstation.control.pd import PDGains
from groundstation.control.schedule import GainSchedule
from groundstation.scenarios.catalogue import AfterCoupling, LiveScenario
from groundstation.scenarios.errors import ScenarioError
from groundstation.scenarios.pair import PairConfig
from groundstation.station.fleet import CouplingPlan, Fleet
from groundstation.station.types import StationMode
from groundstation.station.validation import Geofence
from groundstation.station.vehicle import VehicleStation

STARTED, INTERCEPT, COUPLED, DONE, ABORTED = "started", "intercept", "coupled", "done", "aborted"


def plan_for(scenario: LiveScenario, pair: PairConfig) -> CouplingPlan:
    return CouplingPlan(
        upper=pair.upper,
        lower=pair.lower,
        intercept=pair.intercept(),
        schedule=scenario.schedule,
        joint=pair.joint(),
        joint_schedule=scenario.joint_schedule,
    )


def after_coupling(
    gs: Fleet,
    upper: str,
    a: AfterCoupling,
    t: float,
    fence: Geofence | None = None,
    margin_m: float = 0.3,
) -> str | None:
    """One post-capture action on the coupled stack's upper station; what it did, or None.

    With a ``fence`` a "goto" is kept ``margin_m`` inside it (the live runner; the lockstep
    scenarios fly in free space)."""
    st = gs.stations[upper]
    if not gs.is_coupled(upper):
        return None
    if a.action == "land":
        gs.land(upper)
        return "the stack lands"
    base = st.track.pos if a.relative else np.zeros(3)
    pos = base + np.asarray(a.position, dtype=float)
    if fence is not None:
        pos = np.asarray(fence.clamp(pos, margin_m))
    gs.goto(t, upper, (float(pos[0]), float(pos[1]), float(pos[2])), st.yaw_sp)
    return f"the stack flies to ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f}) m"


def view_of(schedule: GainSchedule, index: int, in_stage_s: float, gains: PDGains) -> ScheduleView:
    """A `ScheduleView` of ``schedule`` at stage ``index`` (live and replayed alike)."""
    adv = schedule.stages[index].advance
    last = index + 1 >= len(schedule.stages)
    return ScheduleView(
        schedule.name,
        schedule.stages[index].name,
        index,
        tuple(x.name for x in schedule.stages),
        in_stage_s,
        gains.kp,
        gains.kd,
        "" if adv is None or last else adv.describe(),
    )


def schedule_view(t: float, st: VehicleStation) -> ScheduleView | None:
    """Where ``st``'s gain schedule is, for the UI (None without one)."""
    s = st.scheduler
    return None if s is None else view_of(s.schedule, s.i, t - s.t_entered, s.gains)


class ScenarioRun:
    """One scenario between two vehicles of the fleet (see the module docstring)."""

    def __init__(
        self,
        scenario: LiveScenario,
        pair: PairConfig,
        fleet: Fleet,
        t0: float,
        geofence: Geofence | None = None,
    ) -> None:
        self.scenario, self.pair, self.fleet, self.t0 = scenario, pair, fleet, t0
        self.plan = plan_for(scenario, pair)
        self.state = STARTED
        self.reason = ""
        self.coupled_t: float | None = None
        self._after = sorted(scenario.after, key=lambda a: a.delay_s)
        self._moving_until: float | None = None
        self._stop_at: tuple[float, float, float] | None = None
        self.fence = geofence or Geofence()
        self.check(self.fence)

    # -- start -------------------------------------------------------------------------
    def check(self, fence: Geofence) -> None:
        """Refuse to start unless both vehicles are where the scenario needs them."""
        sc, p = self.scenario, self.pair
        up, lo = self.fleet.stations[p.upper], self.fleet.stations[p.lower]
        if lo.mode not in (StationMode.HOLD, StationMode.GOTO):
            raise ScenarioError(
                f"{sc.name}: the lower vehicle {p.lower} must fly (hold or goto), "
                f"it is in {lo.mode.value}"
            )
        if sc.upper_flying:
            if up.mode not in (StationMode.HOLD, StationMode.GOTO):
                raise ScenarioError(
                    f"{sc.name}: the upper vehicle {p.upper} must fly (hold or goto) above "
                    f"{p.lower}, it is in {up.mode.value}"
                )
            dz = float(up.track.pos[2] - lo.track.pos[2])
            if dz < p.data.linkage_offset_m:
                raise ScenarioError(
                    f"{sc.name}: {p.upper} must be above {p.lower} (it docks from above): "
                    f"dz = {dz:.2f} m, needs >= {p.data.linkage_offset_m:.2f} m"
                )
        elif up.mode not in (StationMode.IDLE, StationMode.HOLD, StationMode.GOTO):
            raise ScenarioError(
                f"{sc.name}: the upper vehicle {p.upper} is in {up.mode.value}; "
                "it needs idle (on the ground, armed), hold or goto"
            )
        if sc.target_velocity_m_s is not None:
            v = np.asarray(sc.target_velocity_m_s, dtype=float)
            speed = float(np.linalg.norm(v))
            start = lo.track.pos.copy()
            travel = _travel_inside(start, v / speed, sc.travel_m, fence, sc.fence_margin_m)
            if travel < 0.5:
                raise ScenarioError(
                    f"{sc.name}: {p.lower} has {travel:.2f} m to the geofence along "
                    f"{tuple(sc.target_velocity_m_s)}; move it back (needs 0.5 m)"
                )
            stop = start + v / speed * travel
            self._stop_at = (float(stop[0]), float(stop[1]), float(stop[2]))
            self._moving_until = self.t0 + travel / speed

    def begin(self) -> list[str]:
        """Start it (after `check` passed): the target moves off, or the chaser launches."""
        sc, p = self.scenario, self.pair
        msgs = [f"scenario {sc.name}: {p.upper} above {p.lower}; {sc.description}"]
        if sc.target_velocity_m_s is not None:
            lo = self.fleet.stations[p.lower]
            pos = lo.track.pos
            self.fleet.goto(
                self.t0,
                p.lower,
                (float(pos[0]), float(pos[1]), float(pos[2])),
                lo.yaw_sp,
                sc.target_velocity_m_s,
            )
            msgs.append(f"scenario {sc.name}: {p.lower} moves at {sc.target_velocity_m_s} m/s")
        return msgs + self.step(self.t0)

    # -- run ---------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        return self.state in (STARTED, INTERCEPT, COUPLED)

    def step(self, t: float) -> list[str]:
        """Advance at time ``t`` (before the fleet's tick); returns event messages."""
        if not self.active:
            return []
        sc, p, gs = self.scenario, self.pair, self.fleet
        up, lo = gs.stations[p.upper], gs.stations[p.lower]
        msgs: list[str] = []
        if self._moving_until is not None and t >= self._moving_until and self._stop_at:
            self._moving_until = None
            if not gs.is_coupled(p.lower):
                gs.goto(t, p.lower, self._stop_at, lo.yaw_sp)
                msgs.append(f"scenario {sc.name}: {p.lower} stops at the end of its run")
        if self.state == STARTED and t >= self.t0 + sc.chaser_delay_s - 1e-9:
            gs.start_intercept(t, self.plan)
            self.state = INTERCEPT
            msgs.append(f"scenario {sc.name}: {p.upper} intercepts {p.lower}")
            return msgs
        if self.state == INTERCEPT:
            if p.upper in gs.coupled_at:
                self.state, self.coupled_t = COUPLED, gs.coupled_at[p.upper]
                msgs.append(f"scenario {sc.name}: coupled at {self.coupled_t - self.t0:.1f} s")
            elif up.mode is not StationMode.INTERCEPT:
                return msgs + self._abort(t, f"{p.upper} left the interception ({up.mode.value})")
            elif lo.mode is StationMode.IDLE:
                return msgs + self._abort(t, f"{p.lower} went idle")
            elif t - self.t0 > sc.timeout_s:
                return msgs + self._abort(t, f"no coupling within {sc.timeout_s:g} s")
        if self.state == COUPLED and self.coupled_t is not None:
            if not gs.is_coupled(p.upper):
                self.state = DONE
                msgs.append(f"scenario {sc.name}: done ({p.upper} {up.mode.value})")
                return msgs
            while self._after and t >= self.coupled_t + self._after[0].delay_s - 1e-9:
                what = after_coupling(gs, p.upper, self._after.pop(0), t, self.fence)
                if what:
                    msgs.append(f"scenario {sc.name}: {what}")
        return msgs

    def _abort(self, t: float, why: str) -> list[str]:
        self.state, self.reason = ABORTED, why
        for n in (self.pair.upper, self.pair.lower):
            st = self.fleet.stations[n]
            if st.mode in (StationMode.INTERCEPT, StationMode.GOTO):
                st.hold()
        self._moving_until = None
        return [f"scenario {self.scenario.name}: aborted, {why}; flying vehicles hold"]

    def status(self, t: float) -> str:
        """One line for the UI: state and time."""
        el = t - self.t0
        if self.state == ABORTED:
            return f"{self.scenario.name}: aborted ({self.reason})"
        if self.state == COUPLED and self.coupled_t is not None:
            return f"{self.scenario.name}: coupled {t - self.coupled_t:.1f} s"
        return f"{self.scenario.name}: {self.state} {el:.1f} s"


def _travel_inside(
    start: np.ndarray, direction: np.ndarray, want_m: float, fence: Geofence, margin: float
) -> float:
    """How far from ``start`` along the unit ``direction`` stays ``margin`` inside the fence."""
    best = want_m
    for i, (lo, hi) in enumerate((fence.x, fence.y, fence.z)):
        d = float(direction[i])
        if abs(d) < 1e-12:
            continue
        edge = (hi - margin) if d > 0 else (lo + margin)
        best = min(best, (edge - float(start[i])) / d)
    return max(0.0, best) if math.isfinite(best) else 0.0
