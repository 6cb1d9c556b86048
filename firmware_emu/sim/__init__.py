"""The lockstep runner: the world (plant, IMU, autopilot twin per vehicle), the ground station's
ticks and each vehicle's wire and radio in one process, deterministic and seeded; its log, its
CSV and PNG outputs and the comparison of runs.

Errors: `SimError` (root), `SimSetupError`, `CompareError`.
"""

from firmware_emu.sim.compare import (
    RunRecord,
    compare_rows,
    compare_table,
    run_from_log,
    select_rows,
    versus,
)
from firmware_emu.sim.coupling import downwash_map, joint_params, pair_data, world_coupling
from firmware_emu.sim.dropout import MocapWatch
from firmware_emu.sim.errors import CompareError, SimError, SimSetupError
from firmware_emu.sim.link import LockstepLink
from firmware_emu.sim.log import SimLog
from firmware_emu.sim.outputs import plot_recording, recording_series, write_states_csv
from firmware_emu.sim.overrides import FW_FIXED, check_fw_overrides, with_gains, with_hl_rate
from firmware_emu.sim.runner import SimConfig, hl_params_for, run_scenario
from firmware_emu.sim.trace import setup_payload, trace_payload
from firmware_emu.sim.world import World, WorldConfig

__all__ = [
    "FW_FIXED",
    "CompareError",
    "LockstepLink",
    "MocapWatch",
    "RunRecord",
    "SimConfig",
    "SimError",
    "SimLog",
    "SimSetupError",
    "World",
    "WorldConfig",
    "check_fw_overrides",
    "compare_rows",
    "compare_table",
    "downwash_map",
    "hl_params_for",
    "joint_params",
    "pair_data",
    "plot_recording",
    "recording_series",
    "run_from_log",
    "run_scenario",
    "select_rows",
    "setup_payload",
    "trace_payload",
    "versus",
    "with_gains",
    "with_hl_rate",
    "world_coupling",
    "write_states_csv",
]
