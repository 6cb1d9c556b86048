"""Scenario descriptions as data, and what a run records and reports."""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from firmware_emu.link.setup import LinkSetup
from firmware_emu.physics.imu import ImuParams
from firmware_emu.physics.vehicles import HORC250, VehicleParams
from firmware_emu.scenarios.metrics import Criterion
from groundstation.control.intercept import InterceptParams
from groundstation.control.pd import PDGains
from groundstation.control.schedule import GainSchedule
from groundstation.control.trim import TrimParams
from groundstation.scenarios.catalogue import AfterCoupling


@dataclass(frozen=True)
class VehicleSetup:
    name: str
    params: VehicleParams = HORC250
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # on the ground [m]
    yaw: float = 0.0  # [rad]
    gains: PDGains | None = None  # HL gains; None → the scenario's default


@dataclass(frozen=True)
class Waypoint:
    """At flight time ``t`` [s], send ``vehicle`` to ``position`` [m] with ``yaw`` [rad]; with a
    ``velocity`` the set point then moves on from ``position`` at that velocity."""

    t: float
    vehicle: str
    position: tuple[float, float, float]
    yaw: float = 0.0
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # set point moves from t [m/s]


@dataclass(frozen=True)
class Push:
    """An external force [N, inertial] on ``vehicle`` for ``duration_s`` from flight time t."""

    t: float
    vehicle: str
    force_n: tuple[float, float, float]
    duration_s: float = 0.1


@dataclass(frozen=True)
class CouplingSpec:
    """A mid-flight coupling in a scenario (THESIS-NOTES §7–§8): who, how, and the laws.

    At flight time ``start_t`` the ``upper`` starts the interception law toward ``lower``. The
    world applies the magnets, capture envelope and (if ``wake``) the wake; the ground station
    flies the stack with the joint controller once it detects the coupling, then ``after``.
    """

    upper: str
    lower: str
    start_t: float  # flight time the chaser starts its interception [s]
    schedule: GainSchedule  # interception gains (thesis 3.3.3)
    joint_schedule: GainSchedule  # joint-controller gains
    intercept: InterceptParams = field(default_factory=InterceptParams)
    lower_active: bool = True  # False: the lower's motors go off at capture
    wake: bool = True  # the world's wake model (wake.py)
    downwash_ff: bool = True  # the ground station's downwash feed-forward
    trim: TrimParams | None = field(default_factory=TrimParams)  # station integral trim
    after: tuple[AfterCoupling, ...] = ()
    magnet: bool = True  # magnet pull before contact


@dataclass
class VehicleRecord:
    """Time series of one vehicle, sampled at the log rate (flight time τ in ``t``)."""

    t: list[float] = field(default_factory=list)
    state: list[np.ndarray] = field(default_factory=list)
    pos_sp: list[np.ndarray] = field(default_factory=list)
    pulses_us: list[tuple[float, ...]] = field(default_factory=list)
    hl_t: list[float] = field(default_factory=list)
    hl_saturated: list[bool] = field(default_factory=list)
    airborne: bool = False  # left the ground during the flight
    contact_steps_at_takeoff: int = 0  # the plant's contact count at lift-off
    contact_steps_end: int = 0
    max_impact_speed_m_s: float = 0.0

    def arrays(self) -> dict[str, np.ndarray]:
        return {
            "t": np.asarray(self.t),
            "state": np.asarray(self.state),
            "pos_sp": np.asarray(self.pos_sp),
            "pulses_us": np.asarray(self.pulses_us),
            "hl_t": np.asarray(self.hl_t),
            "hl_saturated": np.asarray(self.hl_saturated, dtype=bool),
        }

    @property
    def contact_steps_in_flight(self) -> int:
        return self.contact_steps_end - self.contact_steps_at_takeoff


@dataclass
class Recording:
    t_flight_start: float = math.nan  # simulated time of the flight's τ = 0 [s]
    vehicles: dict[str, VehicleRecord] = field(default_factory=dict)
    events: list[tuple[float, str]] = field(default_factory=list)
    captures: list[Any] = field(default_factory=list)  # world_coupling.CaptureEvent, every contact
    coupling_detected_t: float = math.nan  # when the ground station saw it [s, simulated time]


@dataclass(frozen=True)
class ScenarioResult:
    name: str
    seed: int
    passed: bool
    criteria: tuple[Criterion, ...]
    metrics: dict[str, float]

    def report(self, expect: Expectation | None = None) -> str:
        """The criteria and metrics; with `expect`, the header says whether the run reproduced
        the expected outcome (a scenario that exists to show an instability "fails" its
        criteria when it reproduces it)."""
        verdict = "PASS" if self.passed else "FAIL"
        if expect is not None and expect.outcome is not Outcome.HOLDS:
            verdict = expect.verdict(self)
        lines = [f"scenario {self.name} (seed {self.seed}): {verdict}"]
        lines += [f"  {c.describe()}" for c in self.criteria]
        extra = {k: v for k, v in self.metrics.items() if k not in {c.name for c in self.criteria}}
        lines += [f"  {k} = {v:.4g}" for k, v in sorted(extra.items())]
        return "\n".join(lines)


class Outcome(enum.Enum):
    """What a scenario is expected to show."""

    HOLDS = "holds"  # the flight meets its criteria (the default)
    DIVERGES = "diverges"  # the flight goes unstable: its stability criteria fail


@dataclass(frozen=True)
class Expectation:
    """A scenario's expected outcome, and how a run is judged against it.

    ``HOLDS``: reproduced when every criterion passes. ``DIVERGES``: reproduced when the flight
    started and at least one of ``diverged_if`` (criterion names; empty: any criterion) failed,
    i.e. the instability the scenario exists to show was seen. ``why`` says where the
    expectation comes from (the thesis's finding).
    """

    outcome: Outcome = Outcome.HOLDS
    diverged_if: tuple[str, ...] = ()
    why: str = ""

    def reproduced(self, result: ScenarioResult) -> bool:
        if self.outcome is Outcome.HOLDS:
            return result.passed
        if not result.criteria:  # the flight never started: nothing was shown
            return False
        watched = [c for c in result.criteria if not self.diverged_if or c.name in self.diverged_if]
        return any(not c.ok for c in watched)

    def verdict(self, result: ScenarioResult) -> str:
        """One line: the expected outcome and whether this run reproduced it."""
        if self.outcome is Outcome.HOLDS:
            return "PASS" if result.passed else "FAIL"
        got = "REPRODUCED" if self.reproduced(result) else "NOT REPRODUCED"
        failed = [c.name for c in result.criteria if not c.ok]
        seen = f"criteria failed: {', '.join(failed)}" if failed else "every criterion passed"
        why = f"; {self.why}" if self.why else ""
        return f"expected: {self.outcome.value} — {got} ({seen}{why})"


Evaluator = Callable[[Recording, "ScenarioSpec"], tuple[list[Criterion], dict[str, float]]]


@dataclass(frozen=True)
class ScenarioSpec:
    name: str
    description: str
    vehicles: tuple[VehicleSetup, ...]
    waypoints: tuple[Waypoint, ...]
    flight_s: float  # flight duration after all vehicles are armed [s]
    evaluate: Evaluator
    pushes: tuple[Push, ...] = ()
    link: LinkSetup = field(default_factory=LinkSetup)  # wire and radio of every vehicle
    gains: PDGains = field(default_factory=lambda: PDGains(kp=(2.0, 2.0, 2.0), kd=(1.7, 1.7, 2.4)))
    hl_rate_hz: float = 20.0
    imu: ImuParams = field(default_factory=ImuParams)
    calibration_s: float | None = None  # autopilot calibration delay; None → its default (40 s)
    figure: str = ""  # the thesis figure it mirrors
    coupling: CouplingSpec | None = None
    expect: Expectation = field(default_factory=Expectation)  # what the run should show
