"""Cycles of one 200 Hz firmware iteration on an ATmega2560 at 16 MHz, measured under simavr.

    python3 benchmarks/firmware_cycles.py                 # builds firmware/build/avr/bench.elf
    python3 benchmarks/firmware_cycles.py --elf E --budget-pct 50

The harness (firmware/bench/cycles_main.cpp) runs the firmware core on the simulated MCU:
400 armed iterations, each converting raw MPU words, estimating attitude, decoding one
16-byte setpoint frame (CRC, dispatch), sending telemetry/heartbeat when due, and stepping the
autopilot (yaw propagation, P→PI, mixer, pulse→timer ticks). It times them with Timer1 at
clk/1 extended by its overflow interrupt, subtracts the bracket's own cost, and checks the
method on __builtin_avr_delay_cycles(10000). The budget is one loop period, 80,000 cycles;
this script exits 1 if the worst iteration (including one that sends telemetry) is above
``--budget-pct`` of it, or if the harness's own checks fail. Stdlib only (the firmware
Makefile runs it with the system python3).
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE = ROOT / "firmware"
DEFAULT_ELF = FIRMWARE / "build" / "avr" / "bench.elf"
PERIOD_PCT = 75.0  # the whole period's work (iteration + 10 Hz telemetry encode) must fit in this


def run_simavr(elf: Path, timeout_s: float = 120.0) -> dict[str, int]:
    """Run the harness; returns its key=value report."""
    if shutil.which("simavr") is None:
        raise SystemExit("simavr not found: apt-get install simavr (see .ci/apt-firmware.txt)")
    proc = subprocess.run(
        ["simavr", "-m", "atmega2560", "-f", "16000000", str(elf)],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    text = re.sub(r"\x1b\[[0-9;]*m", "", proc.stdout + proc.stderr)
    lines = re.findall(r"QL_BENCH((?: \w+=-?\d+)+)", text)  # simavr prints ~256 chars per line
    if not lines:
        raise SystemExit(f"no QL_BENCH line in the simavr output (rc {proc.returncode}):\n{text}")
    return {k: int(v) for line in lines for k, v in re.findall(r"(\w+)=(-?\d+)", line)}


def check(r: dict[str, int], budget_pct: float) -> list[str]:
    """Problems with a report: failed self-checks or an iteration over the budget."""
    problems = []
    if abs(r["delay10000"] - 10000) > 2:
        problems.append(f"timer method off: a 10000-cycle delay measured {r['delay10000']}")
    if r["crc"] != 0x29B1:
        problems.append(
            f"CRC-16/CCITT-FALSE check value on the AVR is 0x{r['crc']:04X}, not 0x29B1"
        )
    if not r["armed"] or r["failsafe"] != 0:
        problems.append("the harness did not measure the armed path (not armed or in failsafe)")
    if r["accepted"] < r["iters"]:
        problems.append(f"only {r['accepted']} of {r['iters']} setpoints accepted")
    limit = r["budget"] * budget_pct / 100.0
    if r["iter_core_max"] > limit:
        problems.append(
            f"worst iteration {r['iter_core_max']} cycles is above {budget_pct:g} % of the "
            f"{r['budget']}-cycle period ({limit:.0f})"
        )
    period_limit = r["budget"] * PERIOD_PCT / 100.0
    if r["iter_max"] > period_limit:
        problems.append(
            f"worst period (iteration + telemetry encode) {r['iter_max']} cycles is above "
            f"{PERIOD_PCT:g} % of {r['budget']}"
        )
    return problems


def report(r: dict[str, int]) -> str:
    b = r["budget"]

    def pct(k: str) -> str:
        return f"{r[k]:6d} cycles  {100.0 * r[k] / b:5.1f} %  {r[k] / (r['f_cpu'] / 1e6):7.0f} µs"

    lines = [
        f"firmware iteration on ATmega2560 @ {r['f_cpu'] / 1e6:.0f} MHz under simavr "
        f"({r['iters']} armed iterations; budget {b} cycles = one 200 Hz period)",
        "  iteration (parse, estimate, control, mix; IMU sample to ESC ticks)",
        f"    max              {pct('iter_core_max')}",
        "  whole period incl. telemetry/heartbeat encode after the ESC write",
        f"    min              {pct('iter_min')}",
        f"    mean             {pct('iter_mean')}",
        f"    max              {pct('iter_max')}",
        f"  parts (max): estimator {r['est_max']}, frame decode+dispatch {r['rx_max']}, "
        f"telemetry capture {r['cap_max']}, autopilot step+mix+ticks {r['step_max']}, "
        f"telemetry+heartbeat encode {r['out_max']}",
        f"  method: Timer1 clk/1 + overflow IRQ, bracket cost {r['overhead']} cycles "
        f"subtracted; check delay_cycles(10000) -> {r['delay10000']}",
    ]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--elf", type=Path, help="harness ELF (default: build it with make)")
    ap.add_argument("--budget-pct", type=float, default=50.0, help="fail above this %% of 80,000")
    args = ap.parse_args()
    elf = args.elf
    if elf is None:
        subprocess.run(["make", "-s", "-C", str(FIRMWARE), "bench"], check=True)
        elf = DEFAULT_ELF
    r = run_simavr(elf)
    print(report(r))
    problems = check(r, args.budget_pct)
    for p in problems:
        print(f"FAIL: {p}", file=sys.stderr)
    if not problems:
        print(
            f"cycle budget OK: iteration {r['iter_core_max']} <= {args.budget_pct:g} % and period "
            f"{r['iter_max']} <= {PERIOD_PCT:g} % of {r['budget']}"
        )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
