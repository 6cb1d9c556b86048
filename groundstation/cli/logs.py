"""CLI plumbing for the log commands: `log info`, `log recover`, `plot`, `replay`.

`log info GS.mcap --truth EMU.mcap` also prints, per vehicle, how the station's estimates
compare with the emulator's truth over the whole run (`replay_truth`: lag and RMS errors).

`plot` puts several logs on one clock with their `clock` records (as `replay` does), so the
emulator's truth and the station's mocap of the same motion line up.

Thin: argument handling and printing; the work is in `mcaplog.recover`, `plots` and `replay`.
Every command first checks its logs (`checks.check_logs`: a file that is not MCAP at all is
refused, exit 2) and its outputs, then passes each log through `usable_log`, so a log whose
writer died (no footer) is recovered on the fly into a temporary file, and the user is told.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from groundstation.cli.checks import check_logs, check_number, check_output
from groundstation.cli.choices import PLOT_KINDS

# The log commands import `groundstation.mcaplog` (mcap, numpy) and the rest when they run, not
# here: the parser is built from this module, and `groundstation --help` should not wait for them.


def open_logs(paths: list[str]) -> list[Path]:
    """Each log as a readable path, recovering incomplete ones on the fly (and saying so)."""
    from groundstation.mcaplog.recover import usable_log

    out: list[Path] = []
    for p in paths:
        usable, report = usable_log(p)
        if report is not None:
            print(
                f"note: {p} is incomplete (its writer did not finish it); recovered "
                f"{report.messages} messages ({report.span_s:.3f} s) into {usable}. "
                f"To keep the fix: groundstation log recover {p}",
                file=sys.stderr,
            )
        out.append(usable)
    return out


def cmd_recover(args: argparse.Namespace) -> int:
    from groundstation.mcaplog.errors import McapLogError
    from groundstation.mcaplog.recover import default_output, recover

    dst = Path(args.output) if args.output else default_output(args.log)
    try:
        report = recover(args.log, dst)  # refuses non-MCAP, writes nothing if nothing is saved
    except McapLogError as e:
        print(f"groundstation: {e}", file=sys.stderr)
        return 2
    for line in report.lines():
        print(line)
    return 0


def cmd_layout(args: argparse.Namespace) -> int:
    """`log layout`: the Foxglove layout (3D view, position and attitude plots per vehicle, link
    statistics, the events) for these vehicles, or where the shipped one is."""
    from groundstation.mcaplog.layout import SHIPPED, layout_text

    vehicles = tuple(args.vehicle) or ("quad1", "quad2")
    if args.output is None and not args.vehicle:
        print(SHIPPED)
    else:
        out = Path(args.output or "quadlink-foxglove-layout.json")
        check_output(out, "-o", (".json",))
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(layout_text(vehicles))
        print(f"wrote {out}")
    print("Foxglove: open the log(s) (File > Open local file; several at once merge), then "
          "Layouts > Import from file… and pick it.", file=sys.stderr)  # fmt: skip
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    from groundstation.mcaplog.errors import McapLogError
    from groundstation.mcaplog.recover import is_complete

    truth = getattr(args, "truth", None)
    check_logs([args.log] + ([truth] if truth is not None else []))
    path = Path(args.log)
    try:
        if is_complete(path):
            rc = _cmd_log_info(args)
            usable = path
        else:
            (usable,) = open_logs([str(path)])
            print(f"file:      {path}  (incomplete: shown from its recovered chunks)")
            rc = _cmd_log_info(argparse.Namespace(**{**vars(args), "log": str(usable)}))
        if rc == 0 and truth is not None:
            for line in truth_lines([usable, *open_logs([truth])]):
                print(line)
    except McapLogError as e:
        print(f"groundstation: {e}", file=sys.stderr)
        return 2
    return rc


def truth_lines(paths: list[Path]) -> list[str]:
    """Per vehicle: the station's estimates against the truth over the whole run."""
    from groundstation.mcaplog.reader import summary
    from groundstation.replay.client import merged_messages
    from groundstation.replay.tracks import truth_tracks

    streams = ("/truth/state", "/station", "/mocap/pose")
    msgs, aligned = merged_messages(
        paths, lambda path: [t for t in summary(path).channels if t.endswith(streams)]
    )
    vehicles = sorted({m.topic.split("/")[1] for m in msgs})
    tracks = truth_tracks(msgs, vehicles, estimate_offset=not aligned)
    if not tracks:
        return ["estimate vs truth: no vehicle has both truth/state and station records"]
    how = "the logs' clocks" if aligned else "truth clock shifted to the station's"
    out = [f"estimate vs truth (whole run; {how}):"]
    for name, tr in sorted(tracks.items()):
        n = tr.whole_run()
        p, v = n.position, n.velocity
        lag_p = "-" if p.lag_s is None else f"{p.lag_s * 1e3:.1f} ms"
        lag_v = "-" if v.lag_s is None else f"{v.lag_s * 1e3:.1f} ms"
        out.append(
            f"  {name}: position lag {lag_p}, RMS {p.rms * 1e3:.2f} mm "
            f"(at lag 0: {p.rms_at_zero * 1e3:.2f} mm){_why(p.why)}; velocity lag {lag_v}, "
            f"RMS {v.rms:.4f} m/s (at 0: {v.rms_at_zero:.4f} m/s){_why(v.why)}; "
            f"clock offset {tr.clock_offset_s:+.4f} s, {p.samples} estimates"
        )
    return out


def _why(why: str) -> str:
    return f" [{why}]" if why else ""


def register(sub: Any, log_sub: Any) -> None:
    """Add `log recover`, `plot` and `replay` (and the recovering `log info`) to the parser."""
    rec = log_sub.add_parser("recover", help="salvage a log whose writer died")
    rec.add_argument("log")
    rec.add_argument(
        "-o",
        "--output",
        default=None,
        help="default: LOG.recovered.mcap; nothing is written if nothing is recoverable (exit 2)",
    )
    rec.set_defaults(func=cmd_recover)
    lay = log_sub.add_parser("layout", help="write a Foxglove layout for quadlink's logs")
    lay.add_argument("-o", "--output", default=None, help="default: print the shipped file's path")
    lay.add_argument("--vehicle", action="append", default=[], help="default: quad1, quad2")
    lay.set_defaults(func=cmd_layout)
    pl = sub.add_parser("plot", help="figures from logs (several logs are overlaid)")
    pl.add_argument("logs", nargs="+", metavar="LOG.mcap")
    pl.add_argument("--out", required=True, help="PNG to write")
    pl.add_argument("--kind", default="position", choices=PLOT_KINDS)
    pl.add_argument("--vehicle", action="append", default=[], help="only this vehicle")
    pl.add_argument("--title", default="")
    pl.add_argument("--no-events", dest="events", action="store_false", help="do not mark events")
    pl.set_defaults(func=cmd_plot)
    rp = sub.add_parser("replay", help="the TUI fed from logs (several merge on one timeline)")
    rp.add_argument("logs", nargs="+", metavar="LOG.mcap")
    rp.add_argument("--speed", type=float, default=1.0, help="0.1 to 50 (default 1)")
    rp.add_argument("--start", type=float, default=0.0, help="seek to this time [s]")
    rp.set_defaults(func=cmd_replay)
    info = log_sub.choices["info"]
    info.add_argument(
        "--truth",
        default=None,
        metavar="EMU.mcap",
        help="the emulator's log of the same run: print the estimate's lag and RMS error",
    )
    info.set_defaults(func=cmd_info)


def cmd_plot(args: argparse.Namespace) -> int:
    from groundstation.figures.data import all_events, figure_panels
    from groundstation.figures.plots import plot_panels
    from groundstation.mcaplog.errors import McapLogError

    check_logs(args.logs)
    check_output(Path(args.out), "--out", (".png", ".pdf", ".svg"))
    try:
        paths = open_logs(args.logs)
        runs = plot_runs(args.logs, paths)
    except McapLogError as e:
        print(f"groundstation: {e}", file=sys.stderr)
        return 2
    if args.vehicle:
        have = sorted({v for r in runs for v in r.vehicles})
        missing = sorted(set(args.vehicle) - set(have))
        if missing:
            print(f"groundstation: --vehicle {', '.join(missing)}: not in the logs (they have "
                  f"{', '.join(have) or 'no vehicle'})", file=sys.stderr)  # fmt: skip
            return 2
    panels = figure_panels(args.kind, runs, args.vehicle or None)
    title = args.title or f"{args.kind}: " + ", ".join(r.name for r in runs)
    try:
        out = plot_panels(panels, Path(args.out), title, all_events(runs) if args.events else [])
    except ValueError as e:
        print(f"groundstation: {e}", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def plot_runs(names: list[str], paths: list[Path]) -> list[Any]:
    """The logs as `figures.data.RunData`, on one clock: each log that records its clock's
    origin (the runtime's, `firmware-emu serve`'s) is moved onto the first such log's clock,
    as `groundstation replay` merges them; lockstep logs stay as they are."""
    from groundstation.figures.data import run_data
    from groundstation.mcaplog.clock import clock_shifts
    from groundstation.mcaplog.reader import read_messages

    shifts = clock_shifts(list(paths))
    return [
        run_data(Path(src).stem, read_messages(p), shift)
        for src, p, shift in zip(names, paths, shifts, strict=True)
    ]


def cmd_replay(args: argparse.Namespace) -> int:
    from groundstation.mcaplog.errors import McapLogError
    from groundstation.replay.client import SPEED_MAX, SPEED_MIN, ReplayClient, Timeline

    check_logs(args.logs)
    check_number(args.speed, "--speed", SPEED_MIN, SPEED_MAX)
    check_number(args.start, "--start [s]", 0.0)
    try:
        paths = open_logs(args.logs)
        timeline = Timeline.from_files(paths)
    except McapLogError as e:
        print(f"groundstation: {e}", file=sys.stderr)
        return 2
    if not timeline.messages:
        print(f"groundstation: nothing to replay: {', '.join(args.logs)} hold no messages",
              file=sys.stderr)  # fmt: skip
        return 2
    span = timeline.t_end - timeline.t0
    if args.start > span:
        print(f"groundstation: --start {args.start:g} s is past the end of the logs "
              f"({span:.1f} s long)", file=sys.stderr)  # fmt: skip
        return 2
    client = ReplayClient(timeline)
    client.set_speed(args.speed)
    if args.start:
        client.seek(args.start)
    from groundstation.tui.app import run_tui

    title = "quadlink — replay " + ", ".join(Path(p).name for p in args.logs)
    run_tui(client, title=title, faults=logged_faults(paths))


def logged_faults(paths: list[Path]) -> dict[str, list[str]]:
    """Per vehicle, the faults an emulator log says it applied (its `fault_lines` metadata,
    written by `firmware-emu serve --fault`), for the replay's link panels."""
    import json

    from groundstation.mcaplog import read_metadata

    out: dict[str, list[str]] = {}
    for path in paths:
        try:
            lines = read_metadata(path).get("fault_lines")
            for name, ds in json.loads(lines or "{}").items():
                out.setdefault(name, []).extend(d for d in ds if d not in out[name])
        except (OSError, ValueError):
            continue  # unreadable, or not JSON: show no faults rather than fail
    return out
    return 0


def _cmd_log_info(args: argparse.Namespace) -> int:
    from groundstation.mcaplog.reader import read_messages, summary
    from groundstation.mcaplog.topics import EVENTS_TOPIC

    path = Path(args.log)
    s = summary(path)
    firsts = [c.first_ns for c in s.channels.values() if c.first_ns is not None]
    lasts = [c.last_ns for c in s.channels.values() if c.last_ns is not None]
    span = (max(lasts) - min(firsts)) / 1e9 if firsts else 0.0
    vehicles = sorted({t.split("/")[1] for t in s.channels if t.count("/") >= 2} - {"runtime"})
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
