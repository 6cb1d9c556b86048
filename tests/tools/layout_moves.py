"""The package-per-concept layout (issue 11): where every module and definition moved.

Data only: `MOVES` (old module → new module), `DEF_MOVES` (definitions that left their
module), `RENAMES` (public names that collided, old → new, per defining module). Read by
`tests/tools/layout_check.py`, which proves that every moved top-level definition is unchanged.
"""

from __future__ import annotations

BASE_COMMIT = "f2f87a5"  # the last commit before the move

GS = "groundstation"
FE = "firmware_emu"

MOVES: dict[str, str] = {
    # groundstation
    f"{GS}.bgfile": f"{GS}.mcaplog.bgfile",
    f"{GS}.cli": f"{GS}.cli.main",
    f"{GS}.logtools": f"{GS}.cli.logs",
    f"{GS}.config": f"{GS}.station.config",
    f"{GS}.emulate": f"{GS}.runtime.emulator",
    f"{GS}.estimation": f"{GS}.station.estimation",
    f"{GS}.fleet": f"{GS}.station.fleet",
    f"{GS}.flightscript": f"{GS}.headless.script",
    f"{GS}.flightscript_runner": f"{GS}.headless.runner",
    f"{GS}.headless": f"{GS}.headless.run",
    f"{GS}.links": f"{GS}.runtime.links",
    f"{GS}.plotlog": f"{GS}.figures.data",
    f"{GS}.plots": f"{GS}.figures.plots",
    f"{GS}.replay": f"{GS}.replay.client",
    f"{GS}.replay_fold": f"{GS}.replay.fold",
    f"{GS}.replay_tracks": f"{GS}.replay.tracks",
    f"{GS}.replay_truth": f"{GS}.replay.truth",
    f"{GS}.runtime": f"{GS}.runtime.shell",
    f"{GS}.runtime_core": f"{GS}.runtime.core",
    f"{GS}.runtime_downlink": f"{GS}.runtime.downlink",
    f"{GS}.runtime_io": f"{GS}.runtime.io",
    f"{GS}.runtime_loop": f"{GS}.runtime.loop",
    f"{GS}.runtime_proc": f"{GS}.runtime.process",
    f"{GS}.runtime_requests": f"{GS}.runtime.requests",
    f"{GS}.runtime_stats": f"{GS}.runtime.stats",
    f"{GS}.runtime_vehicle": f"{GS}.runtime.vehicle",
    f"{GS}.station": f"{GS}.station.vehicle",
    f"{GS}.station_types": f"{GS}.station.types",
    f"{GS}.validation": f"{GS}.station.validation",
    f"{GS}.mcaplog.schemas": f"{GS}.mcaplog.schemas.registry",
    f"{GS}.mcaplog.schemas_loop": f"{GS}.mcaplog.schemas.loop",
    f"{GS}.mcaplog.schema_build": f"{GS}.mcaplog.schemas.build",
    f"{GS}.tui.replay_actions": f"{GS}.tui.replay.actions",
    f"{GS}.tui.replay_controls": f"{GS}.tui.replay.controls",
    f"{GS}.tui.widgets.vehicle_column": f"{GS}.tui.widgets.column",  # beside vehicle_panel
    # firmware_emu
    f"{FE}.aero": f"{FE}.coupling.aero",
    f"{FE}.autopilot": f"{FE}.autopilot.autopilot",
    f"{FE}.autopilot_calibration": f"{FE}.autopilot.calibration",
    f"{FE}.autopilot_control": f"{FE}.autopilot.control",
    f"{FE}.autopilot_params": f"{FE}.autopilot.params",
    f"{FE}.autopilot_types": f"{FE}.autopilot.types",
    f"{FE}.firmware": f"{FE}.autopilot.comms",
    f"{FE}.capture": f"{FE}.coupling.capture",
    f"{FE}.cli": f"{FE}.cli.main",
    f"{FE}.cli_sim": f"{FE}.cli.sim",
    f"{FE}.compare": f"{FE}.sim.compare",
    f"{FE}.coupling": f"{FE}.coupling.body",
    f"{FE}.dynamics": f"{FE}.physics.dynamics",
    f"{FE}.impact": f"{FE}.coupling.impact",
    f"{FE}.imu": f"{FE}.physics.imu",
    f"{FE}.link_model": f"{FE}.link.model",
    f"{FE}.openloop": f"{FE}.scenarios.openloop",
    f"{FE}.outputs": f"{FE}.sim.outputs",
    f"{FE}.profiles": f"{FE}.physics.profiles",
    f"{FE}.replay": f"{FE}.regression.rerun",
    f"{FE}.rotations": f"{FE}.physics.rotations",
    f"{FE}.serve": f"{FE}.serve.server",
    f"{FE}.serve_rt": f"{FE}.serve.ports",
    f"{FE}.servelog": f"{FE}.serve.log",
    f"{FE}.sim": f"{FE}.sim.runner",
    f"{FE}.sim_coupling": f"{FE}.sim.coupling",
    f"{FE}.sim_link": f"{FE}.sim.link",
    f"{FE}.sim_overrides": f"{FE}.sim.overrides",
    f"{FE}.simlog": f"{FE}.sim.log",
    f"{FE}.vehicles": f"{FE}.physics.vehicles",
    f"{FE}.wake": f"{FE}.coupling.wake",
    f"{FE}.world": f"{FE}.sim.world",
    f"{FE}.world_coupling": f"{FE}.coupling.mechanics",
    f"{FE}.scenarios.coupling_metrics": f"{FE}.scenarios.coupling",  # with the scenarios it judges
    # firmware/host (top-level modules there: the tests put firmware/host on sys.path)
    "qlcore": "qlcore",
    "qlcore_control": "qlcore.control",
    "qlcore_firmware": "qlcore.firmware",
    "qlcore_lib": "qlcore.lib",
    "qlcore_parser": "qlcore.parser",
    "qlcore_structs": "qlcore.structs",
    "fwdiff": "fwdiff",
    "fwdiff_compare": "fwdiff.compare",
    "fwdiff_lockstep": "fwdiff.lockstep",
    "fwdiff_scenario": "fwdiff.scenario",
    "fwdiff_streams": "fwdiff.streams",
}

# (old module, names) → new module: definitions that left their module for one that holds
# their concept (errors to their package's root module, a shared piece to where it belongs).
DEF_MOVES: list[tuple[str, tuple[str, ...], str]] = [
    (f"{GS}.runtime_stats", ("ClockMapper",), f"{GS}.mocap.clock"),
    (f"{GS}.config", ("StationSettings",), f"{GS}.runtime.settings"),
    (f"{GS}.mocap", ("MocapFrame",), f"{GS}.mocap.frame"),
    (f"{GS}.cli", ("_cmd_log_info",), f"{GS}.cli.logs"),
    (f"{GS}.control.pd", ("ControlError",), f"{GS}.control.errors"),
    (f"{GS}.mcaplog.topics", ("McapLogError",), f"{GS}.mcaplog.errors"),
    (f"{GS}.station_types", ("StationError",), f"{GS}.station.errors"),
    (f"{GS}.validation", ("ValidationError",), f"{GS}.station.errors"),
    (f"{GS}.flightscript", ("ScriptError",), f"{GS}.headless.errors"),
    (f"{GS}.scenarios.runner", ("ScenarioError",), f"{GS}.scenarios.errors"),
    (f"{GS}.scenarios.pair", ("PairError",), f"{GS}.scenarios.errors"),
    (f"{GS}.emulate", ("EmulatorError",), f"{GS}.runtime.errors"),
    (f"{FE}.replay", ("setup_payload", "trace_payload"), f"{FE}.sim.trace"),
    (f"{FE}.replay", ("_cmd_replay", "add_command"), f"{FE}.cli.replay"),
    (f"{FE}.replay", ("ReplayError",), f"{FE}.regression.errors"),
    (f"{FE}.sim_link", ("LinkSetup",), f"{FE}.link.setup"),
    (f"{FE}.autopilot_types", ("AutopilotError",), f"{FE}.autopilot.errors"),
    (f"{FE}.coupling", ("CouplingError",), f"{FE}.coupling.errors"),
    (f"{FE}.aero", ("AeroError",), f"{FE}.coupling.errors"),
    (f"{FE}.link_model", ("LinkError",), f"{FE}.link.errors"),
    (f"{FE}.sim_overrides", ("SimSetupError",), f"{FE}.sim.errors"),
    (f"{FE}.compare", ("CompareError",), f"{FE}.sim.errors"),
]

# (defining old module, old name) → new name: public names that were defined twice.
RENAMES: dict[tuple[str, str], str] = {
    (f"{GS}.station_types", "Mode"): "StationMode",
    (f"{FE}.autopilot_types", "Mode"): "AutopilotMode",
    (f"{GS}.runtime_vehicle", "VehicleLink"): "VehiclePort",
    (f"{FE}.sim_link", "VehicleLink"): "LockstepLink",
    (f"{GS}.fleet", "GroundStation"): "Fleet",
    (f"{GS}.config", "StationSettings"): "RuntimeSettings",
    (f"{GS}.runtime_vehicle", "describe"): "request_payload",
    (f"{GS}.tui.messages", "describe"): "request_text",
    ("qlcore_firmware", "Firmware"): "CoreFirmware",
    ("qlcore_parser", "V1Decoder"): "CoreV1Decoder",
    ("qlcore_parser", "V2Decoder"): "CoreV2Decoder",
}
