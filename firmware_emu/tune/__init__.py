"""Gain search: an Optuna (TPE) study whose trials are sweeps of seeds on the sweep executor
(Dask), with a lexicographic objective encoded as one scalar (`objective.py`), the scenario's
defaults as the first trial, and the study stored (SQLite) next to the runs' table so it
resumes. `firmware-emu tune SPEC`.

Errors: `TuneError` (root), `StudyMismatchError`; a spec's own errors are `sweep.SpecError`.
"""

from firmware_emu.tune.errors import StudyMismatchError, TuneError
from firmware_emu.tune.objective import PENALTY, Objective, value
from firmware_emu.tune.spec import TuneSpec, parse_tune_spec
from firmware_emu.tune.study import (
    TrialResult,
    TuneResult,
    describe_best,
    fingerprint,
    open_study,
    trial_tasks,
    tune,
)

__all__ = [
    "PENALTY",
    "Objective",
    "StudyMismatchError",
    "TrialResult",
    "TuneError",
    "TuneResult",
    "TuneSpec",
    "describe_best",
    "fingerprint",
    "open_study",
    "parse_tune_spec",
    "trial_tasks",
    "tune",
    "value",
]
