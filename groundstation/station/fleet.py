"""The ground station for several vehicles: one tick for all of them, interception and coupling.

Each `VehicleStation` flies one vehicle; `Fleet` ticks them together so that each sees
the others' tracks (interception, downwash feed-forward), starts an interception from a
`CouplingPlan`, and decides from motion capture alone when a capture has happened
(`control.joint.CouplingDetector`: the two bodies hold the coupled geometry and move as one).
Then both stations switch to COUPLED: the upper's computes the joint controller for the stack
and hands the lower's station its share. Pure: time and frames are arguments.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from groundstation.control.intercept import InterceptParams
from groundstation.control.joint import CouplingDetector, DetectorParams, JointParams
from groundstation.control.schedule import GainSchedule
from groundstation.mocap.frame import MocapFrame
from groundstation.station.types import StationMode, StationTick, Track
from groundstation.station.validation import Geofence
from groundstation.station.vehicle import VehicleStation

TARGET_MANEUVER = "target_maneuver"  # the event a new set point of a chased vehicle raises


@dataclass(frozen=True)
class CouplingPlan:
    """Who couples onto whom, with which laws and schedules."""

    upper: str  # the chaser, on top once coupled
    lower: str  # the target
    intercept: InterceptParams
    schedule: GainSchedule  # interception gains (thesis 3.3.3)
    joint: JointParams
    joint_schedule: GainSchedule  # joint-controller gains after coupling
    detector: DetectorParams = field(default_factory=DetectorParams)


class Fleet:
    """All vehicles' stations, ticked together.

    With a ``fence`` (the live runtime's geofence) the brake set point of a stack caught moving
    is kept ``fence_margin_m`` inside it; the lockstep scenarios fly in free space (none)."""

    def __init__(
        self,
        stations: Mapping[str, VehicleStation],
        fence: Geofence | None = None,
        fence_margin_m: float = 0.3,
    ) -> None:
        self.stations = dict(stations)
        self.fence, self.fence_margin_m = fence, fence_margin_m
        self.plans: dict[str, CouplingPlan] = {}
        self._detectors: dict[str, CouplingDetector] = {}
        self.coupled_at: dict[str, float] = {}  # upper → time the coupling was detected [s]

    # -- operator requests -------------------------------------------------------------
    def goto(
        self,
        t: float,
        name: str,
        position: tuple[float, float, float],
        yaw: float = 0.0,
        velocity: tuple[float, float, float] | None = None,
    ) -> None:
        """Send ``name`` to a set point (moving from now at ``velocity``); chasers are told.

        A coupled lower vehicle has no set points of its own (the stack flies on the upper's):
        the request is logged and dropped.
        """
        st = self.stations[name]
        if st.mode is StationMode.COUPLED and not st.upper_role:
            st.note(f"{name}: set point ignored, coupled below {st.target}")
            return
        st.goto(position, yaw, velocity, t_ref=t)
        for chaser, plan in self.plans.items():
            st = self.stations[chaser]
            if plan.lower == name and st.mode is StationMode.INTERCEPT and st.scheduler is not None:
                for msg in st.scheduler.notify(t, TARGET_MANEUVER):
                    st.note(f"{chaser}: {msg}")

    def land(self, name: str) -> None:
        self.stations[name].land()

    def start_intercept(self, t: float, plan: CouplingPlan) -> None:
        """The chaser starts the interception law toward the target."""
        self.plans[plan.upper] = plan
        self._detectors[plan.upper] = CouplingDetector(plan.joint.linkage_offset_m, plan.detector)
        self.stations[plan.upper].intercept(t, plan.lower, plan.intercept, plan.schedule)

    def is_coupled(self, name: str) -> bool:
        return self.stations[name].mode is StationMode.COUPLED

    # -- the tick ------------------------------------------------------------------------
    def tick(self, t: float, frames: Mapping[str, MocapFrame | None]) -> dict[str, StationTick]:
        """One high-level step of every vehicle with its newest frame (missing: none)."""
        tracks = {n: st.observe(t, frames.get(n)) for n, st in self.stations.items()}
        for upper, plan in self.plans.items():
            if upper not in self.coupled_at:
                self._detect(t, plan, tracks)
        uppers = [
            n for n, st in self.stations.items() if st.mode is StationMode.COUPLED and st.upper_role
        ]
        order = uppers + [n for n in self.stations if n not in uppers]
        out: dict[str, StationTick] = {}
        for n in order:
            st = self.stations[n]
            out[n] = st.command(t, tracks)
            if n in uppers and st.target is not None:
                self._hand_over(st, self.stations[st.target])
        return {n: out[n] for n in self.stations}

    def _detect(self, t: float, plan: CouplingPlan, tracks: Mapping[str, Track]) -> None:
        up, lo = self.stations[plan.upper], self.stations[plan.lower]
        if up.mode is not StationMode.INTERCEPT:
            return
        tu, tl = tracks[plan.upper], tracks[plan.lower]
        if not self._detectors[plan.upper].update(tu.pos - tl.pos, tu.vel - tl.vel):
            return
        self.coupled_at[plan.upper] = t
        d = tu.pos - tl.pos
        up.note(
            f"{plan.upper}: coupling detected from motion capture (dz {d[2]:.3f} m, "
            f"lateral {1e3 * math.hypot(d[0], d[1]):.0f} mm)"
        )
        up.couple(t, plan.lower, True, plan.joint, plan.joint_schedule)
        lo.couple(t, plan.upper, False, plan.joint)
        if self.fence is not None:
            caught = (float(up.pos_sp[0]), float(up.pos_sp[1]), float(up.pos_sp[2]))
            inside = self.fence.clamp(caught, self.fence_margin_m)
            if inside != caught:
                up.note(
                    f"{plan.upper}: brake set point ({', '.join(f'{c:.2f}' for c in caught)}) m "
                    f"moved {self.fence_margin_m:g} m inside the geofence, to "
                    f"({', '.join(f'{c:.2f}' for c in inside)}) m"
                )
                up.pos_sp = np.array(inside, dtype=float)

    @staticmethod
    def _hand_over(up: VehicleStation, lo: VehicleStation) -> None:
        """Give the lower's station its share of the joint output (or idle it with the upper)."""
        if up.mode is not StationMode.COUPLED:
            if lo.mode is StationMode.COUPLED:
                lo.idle()
            return
        lo.joint_out = up.joint_out
        off = 0.0 if up.joint is None else up.joint.linkage_offset_m
        lo.reference_pos = up.reference_pos - np.array([0.0, 0.0, off])
