"""Differential harness: the C core (via qlcore) against the Python reference, same inputs.

Parser streams are built with the protocol fuzzers' own generators and corruptions
(tests/support/corruption.py: message makers, `corrupt`; the event layout of the `run` in
tests/groundstation/protocol/test_protocol_corruption.py),
then cut into random chunks with idle gaps; `compare_parsers` feeds one stream to both
decoders and raises `MismatchError` at the first chunk where the decoded messages, the counters or
the pending byte counts differ. `run_firmware_scenario` flies a `Scenario` through the twin and
the C firmware in lockstep.

This module re-exports the pieces, which live by concept in:

- `fwdiff.streams`: `Stream`, `fuzz_streams`, `noise_streams` (stream generation).
- `fwdiff.compare`: `MismatchError`, `compare_parsers` and the per-tick lockstep checks with
  their tolerances (`PULSE_TOL_US`, `ANGLE_TOL_RAD`, `RATE_TOL`, `INTEGRATOR_TOL_US`).
- `fwdiff.scenario`: `Scenario`, `Report` and the ground station's script.
- `fwdiff.lockstep`: `run_firmware_scenario`, `STEP_US` (the lockstep flight).
"""

from __future__ import annotations

from fwdiff.compare import (
    ANGLE_TOL_RAD,
    INTEGRATOR_TOL_US,
    PULSE_TOL_US,
    RATE_TOL,
    MismatchError,
    _compare_outgoing,
    _compare_state,
    _counters,
    _wrap_diff,
    compare_parsers,
)
from fwdiff.lockstep import STEP_US, run_firmware_scenario
from fwdiff.scenario import Report, Scenario, _ground_script
from fwdiff.streams import Stream, _chunked, fuzz_streams, noise_streams

__all__ = [
    "ANGLE_TOL_RAD",
    "INTEGRATOR_TOL_US",
    "PULSE_TOL_US",
    "RATE_TOL",
    "STEP_US",
    "MismatchError",
    "Report",
    "Scenario",
    "Stream",
    "_chunked",
    "_compare_outgoing",
    "_compare_state",
    "_counters",
    "_ground_script",
    "_wrap_diff",
    "compare_parsers",
    "fuzz_streams",
    "noise_streams",
    "run_firmware_scenario",
]
