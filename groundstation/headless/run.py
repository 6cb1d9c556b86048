"""`groundstation --headless SCRIPT`: a flight script against the live runtime, no UI.

A thin shell: the same `RuntimeProcess` the TUI holds, polled at 50 Hz; the pure
`ScriptRunner` decides what to send; events and step results are printed as they happen, a
summary at the end. Exit status 0 when every step passed, 1 otherwise.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from groundstation.bus import EventRecord, RequestResult, RuntimeClient, Snapshot, VehicleAction
from groundstation.headless.runner import EmulatorAction, ScriptRunner
from groundstation.headless.script import FlightScript, condition

POLL_S = 0.02


class FaultInjector(Protocol):
    """What `emulator kill` / `emulator restart` steps act on: a
    `groundstation.runtime.emulator.Emulator`
    (or, in tests, anything else that can cut and restore a link)."""

    def kill(self) -> None: ...

    def restart(self) -> None: ...


@dataclass
class HeadlessResult:
    ok: bool
    runner: ScriptRunner
    snapshot: Snapshot | None
    events: list[EventRecord] = field(default_factory=list)
    answers: list[RequestResult] = field(default_factory=list)
    aborted: bool = False


def _fmt_t(t: float) -> str:
    return f"{t:8.2f} s"


def run_script(
    script: FlightScript,
    client: RuntimeClient,
    emulator: FaultInjector | None = None,
    on_fail: str = "land",
    out: Callable[[str], None] = print,
    max_s: float = 3600.0,
) -> HeadlessResult:
    """Run `script` to its end (or first failure); then, on failure, `on_fail` (land|kill|none)."""
    runner = ScriptRunner(script)
    res = HeadlessResult(False, runner, None)
    t0 = time.monotonic()
    printed = 0

    def pump() -> list[RequestResult]:
        answers = []
        for m in client.poll():
            if isinstance(m, Snapshot):
                res.snapshot = m
            elif isinstance(m, EventRecord):
                res.events.append(m)
                tag = "" if m.level == "info" else f"[{m.level}] "
                out(f"  {_fmt_t(time.monotonic() - t0)}  {tag}{m.message}")
            elif isinstance(m, RequestResult):
                answers.append(m)
                res.answers.append(m)
        return answers

    while not runner.done and time.monotonic() - t0 < max_s:
        answers = pump()
        t = time.monotonic() - t0
        for act in runner.update(t, res.snapshot, answers):
            if isinstance(act, EmulatorAction):
                ok, msg = _emulator(emulator, act.what)
                runner.emulator_done(time.monotonic() - t0, ok, msg)
            else:
                client.send(act)
        while printed < len(runner.results):
            r = runner.results[printed]
            printed += 1
            mark = "ok  " if r.ok else "FAIL"
            msg = f": {r.message}" if r.message else ""
            out(f"{mark} {_fmt_t(r.t_end)}  line {r.step.line}: {r.step.text}{msg}")
        time.sleep(POLL_S)
    res.ok = not runner.failed and runner.done
    if not res.ok and on_fail != "none":
        res.aborted = True
        _abort(client, res, on_fail, out, pump)
    return res


def _emulator(emu: FaultInjector | None, what: str) -> tuple[bool, str]:
    if emu is None:
        return False, "no emulator: 'emulator' steps need --emulate"
    try:
        if what == "kill":
            emu.kill()
            return True, "emulator killed (SIGKILL)"
        t_a = time.monotonic()
        emu.restart()
        ptys = getattr(emu, "ptys", "")
        return True, f"emulator restarted in {time.monotonic() - t_a:.2f} s {ptys}".rstrip()
    except Exception as e:
        return False, f"emulator {what} failed: {e}"


def _abort(
    client: RuntimeClient,
    res: HeadlessResult,
    how: str,
    out: Callable[[str], None],
    pump: Callable[[], list[RequestResult]],
) -> None:
    out(f"script failed: {how} every vehicle")
    client.send(VehicleAction("*", "kill" if how == "kill" else "land"))
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        pump()
        s = res.snapshot
        if s is not None and all(
            condition(v, "landed", (), {}) or v.armed is not True for v in s.vehicles
        ):
            break
        time.sleep(POLL_S)


def summary_lines(res: HeadlessResult, run: object | None = None) -> list[str]:
    """The final summary: steps, vehicles, loop timing, log."""
    r = res.runner
    passed = sum(1 for x in r.results if x.ok)
    lines = [
        "",
        f"script {r.script.name}: {'PASSED' if res.ok else 'FAILED'} "
        f"({passed}/{len(r.script.steps)} steps passed"
        + (f", {len(r.skipped())} skipped" if r.skipped() else "")
        + (", aborted: landed what flew" if res.aborted else "")
        + ")",
    ]
    for x in r.results:
        if not x.ok:
            lines.append(f"  failed: line {x.step.line}: {x.step.text}: {x.message}")
    s = res.snapshot
    if s is not None:
        for v in s.vehicles:
            pos = (
                "-" if v.position is None else "(" + ", ".join(f"{c:.2f}" for c in v.position) + ")"
            )
            lat = v.link.latency_p50_s
            lat99 = v.link.latency_p99_s
            lat_s = "-" if lat is None or lat99 is None else f"{lat * 1e3:.0f}/{lat99 * 1e3:.0f} ms"
            lines.append(
                f"  {v.name}: {v.station_mode}, at {pos}, armed {v.armed}, failsafe {v.failsafe}, "
                f"link {v.link.state} (reconnects {v.link.reconnects}, latency p50/p99 {lat_s})"
            )
    if run is not None:
        p50 = getattr(run, "period_error_p50_s", None)
        p99 = getattr(run, "period_error_p99_s", None)
        if p50 is not None and p99 is not None:
            lines.append(
                f"  HL loop {getattr(run, 'rate_hz', 0):g} Hz, {getattr(run, 'ticks', 0)} ticks: "
                f"period error p50 {p50 * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms, max "
                f"{getattr(run, 'period_error_max_s', 0) * 1e3:.2f} ms "
                f"({getattr(run, 'scheduling', '')}); CPU "
                f"{getattr(run, 'cpu_user_s', 0) + getattr(run, 'cpu_system_s', 0):.2f} s"
            )
        lines.append(f"  log {getattr(run, 'log_path', '?')}")
    return lines
