"""The firmware's hardware watchdog (firmware/board/watchdog.{h,cpp}), proven under simavr.

firmware/bench/wdt_test.cpp links the firmware's own board/watchdog.o into a harness that
runs a chain of boots sharing a .noinit record (simavr keeps SRAM across its resets):
power-on -> jump to 0 -> 500 ms of a kicked 5 ms loop, then a hang -> watchdog reset ->
200 ms without a kick -> jump to 0. simavr counts cycles, so every number here is exact and
the same on every run; nothing depends on the wall clock. The last tests check that the
flight firmware itself contains the watchdog, and that the harness catches a broken boot hook.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import qlcore

from tests.support.paths import ROOT

FIRMWARE = ROOT / "firmware"
AVR = FIRMWARE / "build" / "avr"
ARDUINO = Path("/usr/share/arduino/hardware/arduino/avr/cores/arduino")
HAVE_AVR = shutil.which("avr-gcc") is not None and ARDUINO.is_dir()
HAVE_SIMAVR = shutil.which("simavr") is not None
pytestmark = [
    pytest.mark.slow,  # builds AVR ELFs and runs them under simavr
    pytest.mark.skipif(not HAVE_AVR, reason="gcc-avr / arduino-core-avr not installed"),
    pytest.mark.skipif(not HAVE_SIMAVR, reason="simavr not installed"),
]

PORF, WDRF, WDE = 0x01, 0x08, 0x08
KICKS, KICK_PERIOD_US = 100, 5000


def make(*args: str) -> subprocess.CompletedProcess[str]:
    r = qlcore.make(*args, check=False)  # one make at a time in the shared build tree
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r


def run_chain(elf: Path) -> list[dict[str, int]]:
    """One dict per boot, from the harness's ``QL_WDT k=v`` lines on UART0."""
    proc = subprocess.run(
        ["simavr", "-m", "atmega2560", "-f", "16000000", str(elf)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    text = re.sub(r"\x1b\[[0-9;]*m", "", proc.stdout + proc.stderr)
    # a line cut by a reset runs into the next boot's: split on the marker, not on newlines
    boots = [dict(re.findall(r"(\w+)=(\d+)", part)) for part in text.split("QL_WDT")[1:]]
    assert boots, f"no QL_WDT output (rc {proc.returncode}):\n{text}"
    return [{k: int(v) for k, v in b.items()} for b in boots]


@pytest.fixture(scope="module")
def boots() -> list[dict[str, int]]:
    make("wdt-test")
    return run_chain(AVR / "wdt_test.elf")


def test_the_chain_runs_its_four_boots_and_no_reset_loop(boots: list[dict[str, int]]) -> None:
    assert [b["boot"] for b in boots] == [1, 2, 3, 4]
    assert [b["phase"] for b in boots] == [0, 1, 2, 3]
    assert "reset_loop" not in boots[-1]
    assert boots[-1]["done"] == 1


def test_first_boot_is_power_on(boots: list[dict[str, int]]) -> None:
    b = boots[0]
    assert b["cause"] & PORF
    assert not b["cause"] & WDRF
    assert b["wdtcsr_boot"] == 0  # simavr powers up with the watchdog off


def test_mcusr_is_cleared_so_no_cause_is_stale(boots: list[dict[str, int]]) -> None:
    assert all(b["mcusr_now"] == 0 for b in boots), boots
    # restarts by a jump to 0 set no MCUSR flag: a cause left over from the reset before
    # (PORF after power-on, WDRF after the watchdog) would show here
    assert boots[1]["cause"] == 0
    assert boots[3]["cause"] == 0


def test_a_kicked_watchdog_does_not_reset(boots: list[dict[str, int]]) -> None:
    timeout_us = boots[1]["timeout_ms"] * 1000
    b = boots[1]
    assert b["kicks"] == KICKS
    assert abs(b["kick_gap_max_us"] - KICK_PERIOD_US) <= 20  # one kick per ~5 ms iteration
    assert b["kicked_us"] >= KICKS * KICK_PERIOD_US > 7 * timeout_us
    # the record written before the reset: all iterations done, so the reset came after them
    assert boots[2]["kicks"] == KICKS


def test_a_hang_is_reset_by_the_watchdog_after_the_configured_timeout(
    boots: list[dict[str, int]],
) -> None:
    b = boots[2]
    assert b["cause"] == WDRF  # exactly: watchdog, and the power-on flag was not kept
    assert b["wdto"] == 2 and b["timeout_ms"] == 64  # WDTO_60MS: 8K cycles of 128 kHz
    assert b["timeout_ms"] == 16 << b["wdto"]
    assert b["hang_ovf"] == 0
    timeout_us = b["timeout_ms"] * 1000
    assert 0.75 * timeout_us <= b["hang_us"] <= 1.25 * timeout_us, b["hang_us"]


def test_after_a_watchdog_reset_the_watchdog_cannot_loop(boots: list[dict[str, int]]) -> None:
    b = boots[2]
    assert b["wdtcsr_boot"] & WDE  # WDRF left the watchdog on (16 ms) at the reset...
    assert b["wdtcsr_now"] == 0  # ...and ql_wdt_init3 turned it off before main()
    assert b["survived_us"] == 200_000  # 200 ms unkicked: > 12x the forced 16 ms timeout


def _disassembly(elf: Path) -> dict[str, str]:
    text = subprocess.run(
        ["avr-objdump", "-d", str(elf)], capture_output=True, text=True, check=True
    ).stdout
    return {
        m.group(1): m.group(2)
        for m in re.finditer(r"^[0-9a-f]+ <([^>]+)>:\n(.*?)(?=\n\n|\Z)", text, re.S | re.M)
    }


def test_the_flight_firmware_contains_the_watchdog() -> None:
    make("firmware")
    elf = AVR / "quadlink_apm.elf"
    nm = subprocess.run(["avr-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    sym = {name: int(addr, 16) for addr, _, name in re.findall(r"^(\w+) (\w) (\S+)$", nm, re.M)}
    # the boot hook sits in .init3: after the stack/r1 setup, before .data is copied
    assert sym["__ctors_end"] <= sym["ql_wdt_init3"] < sym["__do_copy_data"]
    fns = _disassembly(elf)
    init3 = fns["ql_wdt_init3"]
    assert re.search(r"in\s+r\d+, 0x34", init3)  # reads MCUSR
    assert re.search(r"out\s+0x34, r1", init3)  # clears MCUSR
    assert re.search(r"sts\s+0x0060, r1", init3)  # WDTCSR = 0: watchdog off
    assert "ret" not in init3.split()  # naked: falls through to .init4
    # setup() ends by starting it: WDTCSR = WDCE|WDE, then WDE|WDP1 (WDTO_60MS)
    assert re.search(r"(jmp|call)\s+0x[0-9a-f]+\s+; 0x[0-9a-f]+ <_Z9wdt_startv>", fns["setup"])
    start = fns["_Z9wdt_startv"]
    assert re.search(r"ldi\s+r\d+, 0x18", start) and re.search(r"ldi\s+r\d+, 0x0A", start)
    assert len(re.findall(r"sts\s+0x0060", start)) == 2
    # and loop() kicks it itself, once
    assert len(re.findall(r"\twdr\b", fns["loop"])) == 1


MUTANTS = {
    # WDE cannot be cleared while WDRF is set: the watchdog stays on at 16 ms -> reset loop
    "mcusr not cleared": ("    MCUSR = 0;", "", "loop"),
    "watchdog left on": ("    wdt_disable();", "", "loop"),
    # clears only the watchdog flag: the power-on flag stays and is read again after the jump
    "only WDRF cleared": ("    MCUSR = 0;", "    MCUSR &= (uint8_t)~_BV(WDRF);", "stale"),
}


@pytest.mark.parametrize("name", sorted(MUTANTS))
def test_a_broken_boot_hook_is_caught(name: str, tmp_path: Path) -> None:
    """Fixtures, not sources: watchdog.cpp with one line broken, linked into the same harness,
    must fail the checks above."""
    old, new, failure = MUTANTS[name]
    src = (FIRMWARE / "board" / "watchdog.cpp").read_text()
    assert old in src
    (tmp_path / "watchdog.cpp").write_text(src.replace(old, new))
    make("wdt-test")
    flags = ["-mmcu=atmega2560", "-DF_CPU=16000000UL", "-Os", "-std=gnu++11", "-fno-exceptions"]
    obj, elf = tmp_path / "watchdog.o", tmp_path / "wdt_test.elf"
    inc = f"-I{FIRMWARE / 'board'}"
    subprocess.run(
        ["avr-g++", *flags, inc, "-c", str(tmp_path / "watchdog.cpp"), "-o", str(obj)], check=True
    )
    harness = AVR / "bench" / "wdt_test.o"  # the same harness object as the real run
    link = ["avr-g++", "-mmcu=atmega2560", "-Wl,--gc-sections", "-o", str(elf)]
    subprocess.run([*link, str(harness), str(obj)], check=True)
    boots = run_chain(elf)
    if failure == "loop":  # reset again and again after the watchdog reset, never survives
        assert boots[-1].get("reset_loop") == 1, boots
        assert all(b["cause"] == WDRF and "survived_us" not in b for b in boots[2:]), boots
    else:  # the chain completes, but a stale cause is read after the first jump
        assert boots[1]["cause"] == PORF and boots[0]["mcusr_now"] == PORF, boots


def test_the_reset_cause_telemetry_reports_on_the_avr_build(boots: list[dict[str, int]]) -> None:
    """`reset_code_of` (board/watchdog.h) as compiled for the ATmega2560: what each boot of the
    chain reports (QL_RESET_*: 0 power-on, 1 external, 2 brown-out, 3 watchdog), and the
    flag combinations a real chip can show."""
    assert [b["code"] for b in boots] == [0, 0, 3, 0]  # power-on, jump, watchdog, jump
    b = boots[0]
    # a power-up explains the rest: with the brown-out detector fused on the rising supply
    # sets BORF too, which must not read as a brown-out on every power-up
    assert b["code_por_bor"] == 0 and b["code_por_ext"] == 0
    assert b["code_wd_bor"] == 3  # the watchdog is the more telling
    assert b["code_bor"] == 2 and b["code_bor_ext"] == 2
    assert b["code_ext"] == 1 and b["code_jtag"] == 0
