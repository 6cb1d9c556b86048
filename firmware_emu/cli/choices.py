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
