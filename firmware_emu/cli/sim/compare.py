"""`firmware-emu compare A.mcap B.mcap ...`: the runs' result records read back, one table
(the first log is the baseline)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def read_run(path: Path) -> Any:
    """A log's metadata and result record, as `compare.RunRecord` (the file I/O of compare)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    from firmware_emu.sim.compare import run_from_log
    from firmware_emu.sim.errors import CompareError
    from groundstation.mcaplog.errors import McapLogError
    from groundstation.mcaplog.reader import read_messages
    from groundstation.mcaplog.recover import check_mcap
    from groundstation.mcaplog.topics import SCENARIO_RESULT_TOPIC

    try:
        check_mcap(path)  # not MCAP at all: refused; a truncated one still has its result
    except McapLogError as e:
        raise CompareError(str(e)) from None
    meta: dict[str, str] = {}
    try:
        with path.open("rb") as f:
            for rec in make_reader(f).iter_metadata():
                if rec.name == "quadlink":
                    meta.update(rec.metadata)
    except (McapError, OSError, ValueError, EOFError, AssertionError):
        pass  # no summary (a crashed writer): the result record may still be there
    try:
        results = [m.data for m in read_messages(path, [SCENARIO_RESULT_TOPIC])]
    except (McapLogError, McapError, OSError, ValueError) as e:
        raise CompareError(f"{path}: not a readable MCAP log ({e})") from None
    return run_from_log(str(path), meta, results)


def cmd_compare(args: argparse.Namespace) -> int:
    from firmware_emu.sim.compare import compare_table
    from firmware_emu.sim.errors import CompareError

    if len(args.logs) < 2:
        print("firmware-emu compare: give at least two logs (the first is the baseline)",
              file=sys.stderr)  # fmt: skip
        return 2
    try:
        runs = [read_run(Path(p)) for p in args.logs]
    except CompareError as e:
        print(f"firmware-emu compare: {e}", file=sys.stderr)
        return 2
    print(compare_table(runs, match=args.match, changed_only=args.changed))
    return 0
