"""The names the parser offers as choices, without importing what they name.

Building the parser (and so `firmware-emu --help`) must not import `firmware_emu.scenarios`:
its modules pull in the physics (numpy, numba, scipy) and take about a second. So the scenario
names are spelled out here; tests/cli/test_startup.py checks that they are exactly
`firmware_emu.scenarios.scenario_names()`, in order. A new scenario is added in both places.
"""

from __future__ import annotations

# `firmware_emu.scenarios.OPEN_LOOP`, then `SCENARIOS`' keys.
SCENARIO_NAMES: tuple[str, ...] = (
    "luukkonen2011",
    "hover",
    "point-to-point",
    "push",
    "two-vehicles",
    "broadcast-latency",
    "static-coupling",
    "intercept",
    "intercept-maneuver",
)
# What `serve --scenario` can place (closed-loop scenarios: not the open-loop profile).
SERVE_SCENARIO_NAMES: tuple[str, ...] = tuple(n for n in SCENARIO_NAMES if n != "luukkonen2011")

# `--fault` (serve, sim; groundstation --emulate passes it on): firmware_emu/faults/parse.py
FAULT_HELP = (
    "a fault, repeatable: KIND[=VALUE][@WHEN][:VEHICLE] (VEHICLE default all). loss=5%%, "
    "ber=1e-4, latency=20ms±5ms (replace the link preset's), outage@30s+3s (no link from 30 s "
    "for 3 s), outage@~60s+2s (at random, mean interval and duration; on all vehicles at the "
    "same instants, as a shared ground radio; one per :VEHICLE for independent radios), "
    "mocap-dropout@40s+2s:quad2, "
    "restart@60s (serve only). Times: s of the run, or ms/min. Seeded by --seed; recorded in the "
    "log's metadata"
)
