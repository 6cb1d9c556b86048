"""Soak: two vehicles fly a repeating pattern over ptys under faults, with every loss counted.

    .venv/bin/python -m benchmarks.soak [--duration 600] [--out DIR] [--seed N] [--json]

(from the repository's root; `--analyse DIR` judges a finished soak's logs again.)

The real thing end to end: `firmware-emu serve` (the firmware twin and the physics, two
vehicles, on ptys) started by the ground station's `Emulator` with `--fault` specs, the
ground-station runtime in its own process (`RuntimeProcess`), and this program as the operator:
each vehicle, whenever it is calibrated, disarmed and seen, is armed and flown round its square
(1 m sides at 1 m, one corner every `LEG_S`), again after every failsafe or restart. Faults,
placed in proportion to the duration (the run's clock, the emulator's time 0):

- 5 % packet loss and a bit error rate of 1e-4 on both links, all the time;
- one 3 s outage per vehicle (quad1 at 30 %, quad2 at 55 % of the run);
- two emulator restarts (40 % and 75 %);
- a 2 s motion-capture dropout per vehicle (quad1 at 20 %, quad2 at 65 %).

It reports, from the logs read back and the processes watched:

- crashes: any process that died unasked (the emulator's own restarts are asked);
- geofence excursions of the truth (the emulator's log) outside the runtime's geofence: must be 0;
- failsafe stages entered (the ground station's /VEH/autopilot), each warranted or not by a
  fault window of that vehicle (outage, dropout or restart, plus 2.5 s for the stages to run);
- the log gaps of each file (longest silence between messages) against the outages;
- corrupt frames counted (the vehicles' parsers, the station's) against accepted: every set
  point a vehicle accepted (decoded from its /VEH/fw/trace bytes) must equal, quantised, one
  the station sent with that sequence number (none may be accepted corrupt under v2's CRC);
- resident memory of each process (least squares, MB per hour, after the first 20 %) and CPU.

The modules, one a concept: `run` (the processes, the faults and the operator: `fly`),
`alignment` (the fault windows moved onto the station's clock: `gs_windows`), `analysis` (what
the logs and samples say: `analyse`), `report` (`checks` and the report's lines) and `cli`
(`main`: fly or analyse again, report, exit status 0 when every check holds).
"""

from benchmarks.soak.alignment import gs_windows
from benchmarks.soak.analysis import analyse, mb_per_hour
from benchmarks.soak.cli import main
from benchmarks.soak.report import checks, report_lines
from benchmarks.soak.run import VEHICLES, Operator, fault_plan, fly

__all__ = [
    "VEHICLES",
    "Operator",
    "analyse",
    "checks",
    "fault_plan",
    "fly",
    "gs_windows",
    "main",
    "mb_per_hour",
    "report_lines",
]
