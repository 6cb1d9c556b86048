"""`groundstation`: the operator's program.

    groundstation log info LOG.mcap     duration, vehicles, topics with counts and rates, events

The live TUI (`groundstation --emulate`) arrives with the ground-station issue; until then the
emulator's lockstep runs (`firmware-emu sim …`) are the main job.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path


def _cmd_log_info(args: argparse.Namespace) -> int:
    from groundstation.mcaplog import EVENTS_TOPIC, read_messages, summary

    path = Path(args.log)
    if not path.is_file():
        print(f"groundstation: no such log file: {path}", file=sys.stderr)
        return 2
    s = summary(path)
    firsts = [c.first_ns for c in s.channels.values() if c.first_ns is not None]
    lasts = [c.last_ns for c in s.channels.values() if c.last_ns is not None]
    span = (max(lasts) - min(firsts)) / 1e9 if firsts else 0.0
    vehicles = sorted({t.split("/")[1] for t in s.channels if t.count("/") >= 2})
    print(f"file:      {path}")
    print(f"complete:  {'yes' if s.complete else 'NO (' + (s.tail_error or 'no footer') + ')'}")
    print(f"duration:  {span:.3f} s   messages: {s.message_count}")
    print(f"vehicles:  {', '.join(vehicles) or '-'}")
    print(f"{'topic':<26} {'schema':<26} {'count':>8} {'rate Hz':>8}")
    for topic, c in sorted(s.channels.items()):
        dur = ((c.last_ns or 0) - (c.first_ns or 0)) / 1e9
        rate = (c.count - 1) / dur if dur > 0 and c.count > 1 else 0.0
        print(f"{topic:<26} {c.schema_name:<26} {c.count:>8} {rate:>8.1f}")
    if EVENTS_TOPIC in s.channels:
        print("events:")
        for m in read_messages(path, [EVENTS_TOPIC]):
            print(f"  {m.log_time_ns / 1e9:10.3f} s  {m.data.get('message', '')}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="groundstation",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="command", required=True)
    log = sub.add_parser("log", help="inspect MCAP logs")
    log_sub = log.add_subparsers(dest="log_command", required=True)
    info = log_sub.add_parser("info", help="summary of a log")
    info.add_argument("log")
    info.set_defaults(func=_cmd_log_info)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
