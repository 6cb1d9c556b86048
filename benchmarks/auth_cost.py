"""What authenticated v2 frames cost: AVR cycles and flash per MAC, bytes per set point, uplink
headroom at 19200 baud (firmware/PROTOCOL.md "Authenticated frames").

    .venv/bin/python benchmarks/auth_cost.py          # builds firmware/build/avr/mac_bench.elf

Cycles: firmware/bench/mac_bench.cpp under simavr (ATmega2560 @ 16 MHz, Timer1 clk/1, the
bracket's own cost subtracted; min/max of 50 runs). Flash: the functions' sizes in that ELF's
symbol table (avr-nm -S). Bytes: real frames from groundstation.protocol, plain and sealed.
The loop with authentication on is `make -C firmware cycles-auth` (the cycle harness with every
frame sealed).
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from firmware_cycles import run_simavr  # noqa: E402

from groundstation.protocol import v2  # noqa: E402
from groundstation.protocol.auth import AuthEncoder  # noqa: E402
from groundstation.protocol.messages import (  # noqa: E402
    Command,
    CommandKind,
    Heartbeat,
    Setpoint,
)

ELF = ROOT / "firmware" / "build" / "avr" / "mac_bench.elf"
LINK_BPS = 1920  # 19200 baud 8N1
GROUPS = {  # symbol (demangled prefix) -> candidate
    "Chaskey": ("ql_chaskey(", "ql_chaskey_schedule(", "permute(", "times_two("),
    "SipHash-2-4": ("ql_siphash24(", "sipround("),
    "auth layer (check, build, record)": (
        "ql_auth_check(", "ql_auth_build_frame(", "ql_auth_init(", "ql_auth_record_parse(",
        "ql_mac_equal(",
    ),
}  # fmt: skip


def sizes(elf: Path) -> dict[str, int]:
    out = subprocess.run(["avr-nm", "-S", "-C", str(elf)], capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    got = {name: 0 for name in GROUPS}
    for line in out.splitlines():
        m = re.match(r"[0-9a-f]+ ([0-9a-f]+) [tT] (.*)", line)
        if not m:
            continue
        for name, prefixes in GROUPS.items():
            if m.group(2).startswith(prefixes):
                got[name] += int(m.group(1), 16)
    return got


def uplink(sealed: bool, rate_hz: float) -> int:
    """Ground → vehicle bytes/s: set points at rate_hz, a heartbeat and a command each second."""
    enc = AuthEncoder(bytes(16), 1) if sealed else None
    frames = [Setpoint(0.0, 0.0, 0.0, 1200.0, 0.0, 0), Heartbeat(1.0, 2, 0),
              Command(CommandKind.ARM, 0)]  # fmt: skip
    n = [len(enc.encode(f) if enc else v2.encode(f)) for f in frames]
    return round(n[0] * rate_hz + n[1] + n[2])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--elf", type=Path, help="mac_bench ELF (default: build it with make)")
    args = ap.parse_args()
    elf = args.elf
    if elf is None:
        subprocess.run(["make", "-s", "-C", str(ROOT / "firmware"), "mac-bench"], check=True)
        elf = ELF
    r = run_simavr(elf)
    if r["accepted"] != r["runs"]:
        print(f"FAIL: ql_auth_check accepted {r['accepted']} of {r['runs']}", file=sys.stderr)
        return 1
    sz = sizes(elf)
    print("AVR cycles (ATmega2560 @ 16 MHz, simavr; min..max of 50 runs)")
    rows = [
        ("Chaskey-8, 16-byte block (a set point's covered bytes)", "chaskey8_16"),
        ("Chaskey-12, 16-byte block", "chaskey12_16"),
        ("Chaskey-12, 7 bytes (a command: one padded block)", "chaskey12_7"),
        ("SipHash-2-4, 16 bytes", "siphash_16"),
        ("SipHash-2-4, 7 bytes", "siphash_7"),
        ("ql_auth_check, sealed set point (Chaskey-12, compare, counter)", "auth_check"),
        ("key schedule (once, at boot)", "schedule"),
    ]
    for label, k in rows:
        us = r[f"{k}_max"] / 16.0
        print(f"  {label:64s} {r[k + '_min']:6d}..{r[k + '_max']:6d}  ({us:5.0f} us)")
    print("flash (avr-gcc -Os, symbol sizes)")
    for name, n in sz.items():
        print(f"  {name:64s} {n:6d} B")
    sp_plain = len(v2.encode(Setpoint(0.0, 0.0, 0.0, 1200.0, 0.0, 0)))
    sp_auth = len(AuthEncoder(bytes(16), 1).encode(Setpoint(0.0, 0.0, 0.0, 1200.0, 0.0, 0)))
    print(f"bytes per set point: {sp_plain} plain, {sp_auth} authenticated")
    for sealed in (False, True):
        up = uplink(sealed, 50.0)
        name = "authenticated" if sealed else "plain"
        print(f"  uplink at 50 Hz, {name:13s}: {up:5d} B/s per link = {100 * up / LINK_BPS:5.1f} % "
              f"(spare {100 - 100 * up / LINK_BPS:5.1f} %); two vehicles on one shared link: "
              f"{2 * up} B/s = {200 * up / LINK_BPS:5.1f} %")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
