"""quadlink's vehicle side: a twin of the APM 2.6 firmware and the vehicles' physics.

`physics` and `coupling` (the world, pure), `autopilot` (the firmware twin, module for module
with firmware/core), `link` (the XBee model), `sim` (lockstep runs), `serve` (real time behind
ptys), `regression` (log re-injection), `scenarios` (the thesis's experiments), `cli`. It may
import the ground station's pure packages (protocol, control, station, scenarios) and mcaplog.
"""

__all__: list[str] = []
