"""`firmware-emu replay LOG.mcap`: the command line of the bit-exact firmware regression."""

from __future__ import annotations

import sys
from typing import Any


# -- CLI --------------------------------------------------------------------------------------
def _cmd_replay(args: Any) -> int:
    from firmware_emu.regression.errors import ReplayError
    from firmware_emu.regression.rerun import parse_overrides, replay_log, report_lines
    from groundstation.mcaplog.errors import McapLogError
    from groundstation.mcaplog.recover import usable_log

    try:
        path, rep = usable_log(args.log)
        if rep is not None:
            print(f"note: {args.log} is incomplete; replaying its {rep.messages} recovered "
                  f"messages ({path})", file=sys.stderr)  # fmt: skip
        results = replay_log(path, args.vehicle or None, parse_overrides(args.override))
    except (ReplayError, McapLogError, OSError, ValueError) as e:
        print(f"firmware-emu: {e}", file=sys.stderr)
        return 2
    for line in report_lines(results):
        print(line)
    return 0 if all(r.ok for r in results) else 1


def add_command(sub: Any) -> None:
    """`firmware-emu replay LOG [--vehicle NAME] [--override FIELD=VALUE ...]`."""
    r = sub.add_parser(
        "replay",
        help="re-inject a recorded run into the firmware twin; report the first divergence",
    )
    r.add_argument(
        "log", help="an MCAP log of `firmware-emu serve` or `sim` (with /<vehicle>/fw/trace)"
    )
    r.add_argument("--vehicle", action="append", default=[], help="only this vehicle")
    r.add_argument(
        "--override",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="change an AutopilotParams field, e.g. rate_p_us=20,20,70 (expect a divergence)",
    )
    r.set_defaults(func=_cmd_replay)
