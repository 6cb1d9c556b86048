"""The app's one-line status bar, as a pure function of what the app knows."""

from __future__ import annotations

from rich.text import Text

from groundstation.bus import Snapshot

SILENT_AFTER_S = 1.0  # no snapshot for this long: the header says so, loudly


def status_text(
    title: str,
    snap: Snapshot | None,
    silent_s: float | None,
    client_error: str | None,
    waited_s: float,
) -> Text:
    """Title, alarms (first: the bar is cut at the right on narrow terminals), clock, HL loop
    health and the scenario. ``silent_s``: since the last snapshot (None: none yet)."""
    t = Text()
    t.append(f" {title} ", "bold reverse")
    if silent_s is not None and silent_s > SILENT_AFTER_S:
        t.append(f" NO DATA FROM RUNTIME {silent_s:.1f} s ", "bold white on red")
    if client_error:
        t.append(f" {client_error} ", "bold white on red")
    if snap is None:
        t.append(f"  waiting for the runtime… {waited_s:4.1f} s", "yellow")
        return t
    t.append(f"  t {snap.t:7.1f} s", "bold")
    t.append(f"  HL {snap.hl_rate_hz:5.1f} Hz", "")
    if snap.hl_period_error_p99_s is not None:
        p99 = snap.hl_period_error_p99_s
        t.append(f" p99 err {p99 * 1e3:.1f} ms", "bold red" if p99 > 2e-3 else "dim")
    if snap.hl_overruns:
        t.append(f" overruns {snap.hl_overruns}", "bold red")
    t.append("  scenario ", "dim")
    shown = snap.scenario_status or snap.scenario
    t.append(shown or "none", "bold cyan" if shown else "dim")
    return t
