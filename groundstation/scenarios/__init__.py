"""Coupling scenarios the ground station runs live: pair data, the catalogue, the runner.

Errors: `ScenarioError` (root: cannot start) and its `PairError` (a pair file or option that
cannot be used).
"""

from groundstation.scenarios.catalogue import (
    DOCK,
    INTERCEPT,
    INTERCEPT_SCHEDULE,
    JOINT_SCHEDULE,
    LAUNCH,
    LIVE_SCENARIOS,
    SCHEDULES,
    STATIC_COUPLING,
    AfterCoupling,
)
from groundstation.scenarios.errors import PairError, ScenarioError
from groundstation.scenarios.pair import PairConfig, PairData
from groundstation.scenarios.runner import (
    ScenarioRun,
    after_coupling,
    plan_for,
    schedule_view,
    view_of,
)

__all__ = [
    "DOCK",
    "INTERCEPT",
    "INTERCEPT_SCHEDULE",
    "JOINT_SCHEDULE",
    "LAUNCH",
    "LIVE_SCENARIOS",
    "SCHEDULES",
    "STATIC_COUPLING",
    "AfterCoupling",
    "PairConfig",
    "PairData",
    "PairError",
    "ScenarioError",
    "ScenarioRun",
    "after_coupling",
    "plan_for",
    "schedule_view",
    "view_of",
]
