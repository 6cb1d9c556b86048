"""The coupling scenarios as data (thesis 3.3, figs 3.9–3.11): gain schedules, what happens
after the coupling, and what the live ground station does to start one.

The same schedules fly the lockstep scenarios (`firmware_emu.scenarios.coupling` imports them)
and the live ones (`runner.ScenarioRun`), so a gain changed here changes both.

* ``static-coupling`` (fig 3.9, "air rescue"): the lower vehicle hovers; the upper, flying
  above it, docks on it from above; 3 s after the coupling the stack lands.
* ``intercept`` (fig 3.10): the lower's set point moves off at 0.4 m/s; 1 s later the upper
  (flying or still on the ground, armed) intercepts and docks; 2 s after the coupling the
  stack climbs 0.5 m. Live, the target's set point stops after `travel_m` (inside the
  geofence), which sends the chaser's schedule back to its low gains as a manoeuvre does.
"""

from __future__ import annotations

from dataclasses import dataclass

from groundstation.control.pd import PDGains
from groundstation.control.schedule import Advance, GainSchedule, Stage

# Interception gains (3.3.3). Launch: ωn ≈ 1 rad/s, ζ ≈ 1, so a 1–2 m initial error stays
# under the 20° tilt limit; pursuit: the foundation's tuned gains (ωn 1.4, ζ 0.6–0.85); docking:
# ωn ≈ 2 rad/s, ζ ≈ 0.8 for the 15 mm capture envelope. Raised after 3 s of low gains
# ("launch" then "reacquire") and after the error stayed < 0.15 m for 1 s; a target manoeuvre
# restarts at "reacquire" (1.5 s of low gains). Docking trim: Ki = 3 < Kp Kd = 12.8.
LAUNCH = PDGains(kp=(1.0, 1.0, 1.5), kd=(2.0, 2.0, 2.4))
PURSUIT = PDGains(kp=(2.0, 2.0, 2.0), kd=(1.7, 1.7, 2.4))
DOCK = PDGains(kp=(4.0, 4.0, 3.0), kd=(3.2, 3.2, 3.2))
INTERCEPT_SCHEDULE = GainSchedule(
    "intercept",
    (
        Stage("launch", LAUNCH, Advance(after_s=1.5)),
        Stage("reacquire", LAUNCH, Advance(after_s=1.5)),
        Stage("pursuit", PURSUIT, Advance(after_s=2.0, error_below_m=0.15, hold_s=1.0)),
        Stage("dock", DOCK, trim_ki=(3.0, 3.0, 1.5)),
    ),
    restart_on=(("target_maneuver", "reacquire"),),
)
# Joint controller (stack, m_T = 1.14 kg): moderate right after coupling, critically damped in z
# (kd = 2 sqrt(kp)); raised after 3 s once the error stayed < 0.1 m for 1 s.
JOINT_MODERATE = PDGains(kp=(1.0, 1.0, 1.0), kd=(1.5, 1.5, 2.0))
JOINT_AGGRESSIVE = PDGains(kp=(2.0, 2.0, 2.25), kd=(2.2, 2.2, 3.0))
JOINT_SCHEDULE = GainSchedule(
    "joint",
    (
        Stage("moderate", JOINT_MODERATE, Advance(after_s=3.0, error_below_m=0.1, hold_s=1.0)),
        Stage("aggressive", JOINT_AGGRESSIVE),
    ),
)


@dataclass(frozen=True)
class AfterCoupling:
    """``delay_s`` after the ground station detects the coupling: fly the stack somewhere.

    ``action`` "goto": the upper to ``position`` [m] (relative to where it was at detection if
    ``relative``); "land": put the lower vehicle on the ground.
    """

    delay_s: float
    action: str = "goto"
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    relative: bool = True


@dataclass(frozen=True)
class LiveScenario:
    """What the live station does when the operator starts a coupling scenario."""

    name: str
    description: str
    schedule: GainSchedule  # the upper's interception gains
    joint_schedule: GainSchedule  # the stack's joint-controller gains
    after: tuple[AfterCoupling, ...]
    upper_flying: bool  # the upper must already fly above the lower (else: armed is enough)
    target_velocity_m_s: tuple[float, float, float] | None = None  # the lower's set point moves
    travel_m: float = 0.0  # ... this far at most, and stops `fence_margin_m` inside the fence [m]
    fence_margin_m: float = 1.0  # room to brake the stack caught at speed (≤ 0.4 m) and more
    chaser_delay_s: float = 0.0  # the interception starts this long after the scenario [s]
    timeout_s: float = 60.0  # not coupled by then: both hold, the scenario ends [s]
    figure: str = ""


STATIC_COUPLING = LiveScenario(
    name="static-coupling",
    description="the upper docks on the hovering lower vehicle; the stack lands (air rescue)",
    schedule=INTERCEPT_SCHEDULE,
    joint_schedule=JOINT_SCHEDULE,
    after=(AfterCoupling(3.0, "land"),),
    upper_flying=True,
    figure="3.9",
)
INTERCEPT = LiveScenario(
    name="intercept",
    description="the lower flies off at 0.4 m/s; 1 s later the upper intercepts and docks on "
    "it; the stack climbs 0.5 m",
    schedule=INTERCEPT_SCHEDULE,
    joint_schedule=JOINT_SCHEDULE,
    after=(AfterCoupling(2.0, "goto", (0.0, 0.0, 0.5)),),
    upper_flying=False,
    target_velocity_m_s=(0.4, 0.0, 0.0),
    travel_m=5.5,
    chaser_delay_s=1.0,
    timeout_s=60.0,
    figure="3.10",
)
SCHEDULES = (INTERCEPT_SCHEDULE, JOINT_SCHEDULE)  # every schedule a scenario flies
LIVE_SCENARIOS: dict[str, LiveScenario] = {s.name: s for s in (STATIC_COUPLING, INTERCEPT)}
