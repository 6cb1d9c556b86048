"""`groundstation --headless flights/two_vehicles.flight --emulate --vehicles 2 --firmware ELF`:
the shipped two-vehicle flight script, unchanged, against two simulated chips (the test ELF
under simavr, one chip per vehicle on its own thread) in real time over ptys.

Every wait is the script's own (its condition and timeout); there is no wall-clock total. The
machine may be loaded: the emulator's loop report (its late ticks, in the emulator's log) and
the chips' real-time factor are printed whatever the outcome, so a flight that fails because
simavr cannot keep up says so with numbers.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from groundstation.cli.main import main
from groundstation.mcaplog.reader import read_messages, summary
from groundstation.mcaplog.topics import EVENTS_TOPIC
from tests.support.hil import short_cal_elf
from tests.support.paths import FLIGHTS

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

FLIGHT = FLIGHTS / "two_vehicles.flight"


def _events(path: Path) -> list[tuple[float, str]]:
    return [(m.log_time_ns / 1e9, str(m.data.get("message", m.data)))
            for m in read_messages(path, [EVENTS_TOPIC])]  # fmt: skip


def test_two_vehicles_flight_script_on_two_simulated_chips(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    elf = short_cal_elf()
    log = tmp_path / "gs.mcap"
    t0 = time.monotonic()
    status = main(["--headless", str(FLIGHT), "--emulate", "--vehicles", "2",
                   "--firmware", str(elf), "--log", str(log)])  # fmt: skip
    wall = time.monotonic() - t0
    out = capsys.readouterr().out
    emu_log = tmp_path / "gs-emu.mcap"
    events = _events(emu_log) if emu_log.exists() else []
    report = [e for _, e in events if e.startswith("loop period error")]
    stalls = [e for _, e in events if e.startswith("stall")]
    t_world = max((t for t, _ in events), default=0.0)
    print(f"\nflight: status {status}, {wall:.1f} s wall, emulator world time {t_world:.1f} s "
          f"(emulator log origin to its last event)")  # fmt: skip
    print("emulator loop report: " + (report[-1] if report else "none (log missing?)"))
    print(f"stalls (world time resynchronised): {len(stalls)} {stalls[:3]}")
    assert status == 0, out + "\n" + "\n".join(report + stalls)
    n_steps = FLIGHT.read_text().count("\n") - sum(
        1 for line in FLIGHT.read_text().splitlines() if not line.strip() or line.startswith("#")
    )
    assert re.search(rf"PASSED \({n_steps}/{n_steps} steps passed\)", out), out
    assert "is below the ground" in out and "outside the geofence" in out
    # both logs complete; the vehicles' telemetry came from the chips (the ELF's 2 s calibration)
    assert summary(log).complete and summary(emu_log).complete
    for v in ("quad1", "quad2"):
        last = list(read_messages(emu_log, [f"/{v}/truth/state"]))[-1].data
        assert last["position"]["z"] < 0.05, (v, last["position"])
    assert report, "the emulator wrote no loop report"
    late = re.search(r"(\d+) late > ([\d.]+) ms", report[-1])
    assert late is not None
    # reported, not judged: the benchmark owns the real-time claim (>= 1.0x, no late
    # ticks); this flight must pass on a loaded machine, so its script decides
    print(f"late ticks: {late.group(1)} (> {late.group(2)} ms)")
