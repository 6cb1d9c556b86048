"""A lockstep hover loads no scipy solver: `solve_ivp` (the RK45 reference, the impact model)
and `brentq` (the capture envelope) load where they are called, ~0.4 s of start-up spared
(issue 14). Checked on a fresh interpreter's modules after a real short run."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import dataclasses, sys
from firmware_emu.scenarios import get_scenario
from firmware_emu.sim.runner import SimConfig, run_scenario
import firmware_emu.sim.log, firmware_emu.coupling.capture, firmware_emu.coupling.impact
spec = dataclasses.replace(get_scenario("hover"), calibration_s=0.5)
run = run_scenario(spec, SimConfig(seed=1, flight_s=0.2))
assert run.sim_seconds > 0.5, run.sim_seconds
print("\\n".join(sorted(sys.modules)))
"""


def test_a_hover_run_imports_neither_scipy_integrate_nor_optimize() -> None:
    out = subprocess.run(
        [sys.executable, "-c", CODE], capture_output=True, text=True, timeout=120, check=True
    )
    mods = set(out.stdout.split())
    assert "firmware_emu.physics.dynamics" in mods  # the run did happen here
    assert not {m for m in mods if m.startswith(("scipy.integrate", "scipy.optimize"))}


def test_the_coupling_solvers_still_load_when_called() -> None:
    code = (
        "import sys\n"
        "from firmware_emu.coupling.body import DEFAULT_ASSEMBLY\n"
        "from firmware_emu.coupling.capture import capture_envelope\n"
        "capture_envelope(DEFAULT_ASSEMBLY, 0.6)\n"
        "print('scipy.optimize' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.split()[-1] == "True"
