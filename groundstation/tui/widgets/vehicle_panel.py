"""One vehicle's status panel: Link, Vehicle and Flight sections, redrawn from a `VehicleView`.

The text of each section is built by a pure function (`link_text`, `vehicle_text`,
`flight_text`) so tests can check it without a terminal; the widget only swaps it in when it
changed, and sets CSS classes (`-armed`, `-failsafe`, `-lost`, `-calibrating`, `-selected`) that
the stylesheet makes loud.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich.text import Span, Text
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.css.query import NoMatches
from textual.reactive import reactive
from textual.widgets import Static

from groundstation.bus import LinkView, TruthCheck, VehicleView
from groundstation.tui.widgets.fmt import DASH, bar, deg, kv, load_style, ms, num, pulse_bars

LINK_STATE_STYLE = {
    "connected": ("● connected", "bold green"),
    "connecting": ("◌ connecting", "bold yellow"),
    "lost": (" ✖ LINK LOST ", "bold white on red"),
}


def short_url(url: str, width: int = 24) -> str:
    """The end of a long port path (the vehicle's name is at the end): "…/links/quad1"."""
    return url if len(url) <= width else "…" + url[-(width - 1) :]


def link_text(
    link: LinkView,
    telemetry_age_s: float | None = None,
    mocap_age_s: float | None = None,
    bar_width: int = 12,
    mocap_rate_hz: float | None = None,
    faults: Sequence[str] = (),
) -> Text:
    label, style = LINK_STATE_STYLE.get(link.state, (link.state, "bold yellow"))
    t = Text.assemble(("LINK ", "bold"), (short_url(link.url), "bold"), "  ", (label, style))
    t.append(f"  {link.protocol}", "dim")
    if link.reconnects:
        t.append(f"  reconnects {link.reconnects}", "yellow")
    t.append("\n")
    t.append_text(
        kv("  frames/s ", f"rx {link.rx_frames_per_s:5.1f}  tx {link.tx_frames_per_s:5.1f}")
    )
    veh = DASH if link.vehicle_bad_frames is None else str(link.vehicle_bad_frames)
    bad_style = "bold red" if link.bad_frames or link.vehicle_bad_frames else ""
    t.append_text(kv("   bad ", f"stn {link.bad_frames} veh {veh}", bad_style))
    t.append("\n")
    p50, p99 = ms(link.latency_p50_s, 5), ms(link.latency_p99_s, 5)
    t.append_text(kv("  latency  ", f"sp→act p50 {p50} p99 {p99} ms"))
    t.append("\n")
    budget = link.budget_bytes_per_s
    worst = max(link.rx_bytes_per_s, link.tx_bytes_per_s)
    frac = worst / budget if budget > 0 else math.inf
    t.append("  bytes/s  ", "dim")
    t.append(bar(frac, bar_width), load_style(frac))
    pct = f"{frac * 100:4.0f}%" if math.isfinite(frac) else "  ?%"
    t.append(f" {pct}", load_style(frac))
    t.append(
        f"  rx {link.rx_bytes_per_s:4.0f} tx {link.tx_bytes_per_s:4.0f} of {budget:.0f}", "dim"
    )
    t.append("\n")
    t.append_text(kv("  data age ", "telemetry "))
    t.append(_age(telemetry_age_s), _age_style(telemetry_age_s))
    t.append("  mocap ")
    t.append(_age(mocap_age_s), _age_style(mocap_age_s))
    t.append(" @ ", "dim")
    t.append(_rate(mocap_rate_hz), _rate_style(mocap_rate_hz, mocap_age_s))
    # the link's alarms on a line of their own (the data ages and mocap rate fill this one)
    alarms = []
    if link.rx_silent_s is not None and link.rx_silent_s > 0.5:
        alarms.append(f"rx silent {link.rx_silent_s:.1f} s")
    if link.dropped_bytes:
        alarms.append(f"dropped {link.dropped_bytes} B")
    if alarms:
        t.append("\n  ")
        t.append("  ".join(alarms), "bold red")
    if link.state != "connected" and link.last_error:
        t.append("\n  ")
        t.append(link.last_error[:60], "bold red")
    if faults:  # injected by the emulator (--fault): what this link and body are put through
        t.append("\n  ")
        t.append_text(kv("faults ", " · ".join(faults), "bold magenta"))
    return t


# a reset that was not a power-up: the firmware hung (watchdog) or the supply sagged (brown-out)
RESET_CAUSE_STYLE = {
    "WATCHDOG": ("WATCHDOG", "bold red"),
    "BROWN_OUT": ("BROWN-OUT", "bold red"),
    "EXTERNAL": ("EXTERNAL", "bold yellow"),
}


def vehicle_text(v: VehicleView) -> Text:
    t = Text("VEHICLE ", "bold")
    mode = v.vehicle_mode
    if mode is None:
        t.append(f"{DASH} no telemetry", "dim")
    else:
        mode_u = mode.upper()
        style = {"ARMED": "bold black on dark_orange", "CALIBRATING": "bold black on yellow"}
        t.append(f" {mode_u} ", style.get(mode_u, "bold green"))
    if v.armed is not None and mode is not None and v.armed != (mode.upper() == "ARMED"):
        t.append(" armed" if v.armed else " disarmed", "bold")
    if v.led_on is not None:
        t.append("  LED ", "dim")
        t.append("● on" if v.led_on else "○ off", "bold yellow" if v.led_on else "dim")
    if v.calibration_remaining_s is not None and v.calibration_remaining_s > 0:
        t.append(f"  calibrating {v.calibration_remaining_s:.1f} s", "bold yellow")
    t.append("\n  ")
    fs = (v.failsafe or "").upper()
    if v.failsafe is None:
        t.append_text(kv("failsafe ", DASH))
    elif fs == "NONE":
        t.append_text(kv("failsafe ", "none", "green"))
    else:
        t.append(f" FAILSAFE {fs} ", "bold white on red")
    t.append_text(kv("  station ", v.station_mode, "bold"))
    if v.schedule is not None:  # a gain schedule runs (interception, joint controller)
        sc = v.schedule
        t.append(f"  {sc.schedule}:", "dim")
        t.append(f"{sc.stage}", "bold cyan")
        t.append(f" {sc.in_stage_s:.1f} s", "dim")
    if v.reset_cause is not None and v.reset_cause.upper() != "POWER_ON":
        label, style = RESET_CAUSE_STYLE.get(v.reset_cause.upper(), (v.reset_cause, "bold red"))
        t.append("\n  ")
        t.append_text(kv("last reset: ", label, style))
    return t


def _age(age_s: float | None) -> str:
    if age_s is None:
        return DASH
    return f"{age_s:.1f} s" if age_s < 10 else f"{age_s:.0f} s"


def _age_style(age_s: float | None) -> str:
    return "bold red" if age_s is not None and age_s > 0.5 else ""


def _rate(rate_hz: float | None) -> str:
    """Motion capture frames/s over the last second (a dash before a frame, and in replay:
    the station record carries no rate)."""
    return DASH if rate_hz is None else f"{rate_hz:.0f} Hz"


def _rate_style(rate_hz: float | None, age_s: float | None) -> str:
    # a frame seen once but none in the last second: as loud as a stale age
    return "bold red" if rate_hz is not None and rate_hz <= 0.0 else _age_style(age_s)


def flight_text(v: VehicleView) -> Text:
    t = Text.assemble(("FLIGHT", "bold"), ("          x       y       z    yaw°", "dim"), "\n")
    pos = v.position
    t.append("  position ", "dim")
    t.append(_row(pos, v.yaw), "bold")
    t.append("\n")
    t.append("  set point", "dim")
    t.append(_row(v.position_sp, v.yaw_sp), "yellow")
    if not v.setpoints_sent:
        t.append("  NOT SENT", "bold white on red")
    t.append("\n")
    ref = v.reference_position
    # a landing ramp, a docking aim; in idle nothing is tracked (the reference is a default)
    if ref is not None and v.station_mode != "idle" and math.dist(ref, v.position_sp) > 0.01:
        t.append("  tracking ", "dim")
        t.append(_row(ref, None)[:-7], "yellow")
        t.append("\n")
    t.append("  error    ", "dim")
    if pos is None:
        t.append(f"{DASH:>8}")
    else:
        err = tuple(s - p for s, p in zip(v.position_sp, pos, strict=True))
        en = math.sqrt(sum(e * e for e in err))
        t.append(_row((err[0], err[1], err[2]), _yaw_err(v)), "bold" if en > 0.1 else "green")
        t.append(f"  |e| {en:.2f} m", "dim")
    t.append("\n")
    if v.truth_check is not None:  # replay beside an emulator log
        t.append_text(truth_text(v.truth_check))
        t.append("\n")
    t.append_text(kv("  attitude°", "   roll   pitch    yaw   (IMU frame)"))
    t.append("\n")
    t.append("  commanded", "dim")
    t.append(_att(v.attitude_cmd), "yellow")
    if v.thrust_cmd_n is not None:
        t.append(f"  {v.thrust_cmd_n:5.2f} N", "dim")
    if v.thrust_cmd_us is not None:
        t.append(f" {v.thrust_cmd_us:4.0f} µs", "dim")
    if v.saturated:
        t.append(" SAT", "bold magenta")
    t.append("\n")
    t.append("  reported ", "dim")
    t.append(_att(v.attitude_reported), "bold")
    t.append("\n")
    t.append("  motors µs", "dim")
    if v.pulses_us is None:
        t.append(f"{DASH:>8}")
    else:
        hot = any(p > 1000.0 for p in v.pulses_us)
        t.append("".join(f"{p:6.0f}" for p in v.pulses_us), "bold" if hot else "dim")
        t.append("  " + pulse_bars(v.pulses_us), "cyan")
    return t


def truth_text(c: TruthCheck) -> Text:
    """`  est−truth   1.2 mm 0.008 m/s  lag p 1.4 v 12.5 ms`: the station's estimate against
    the emulator's truth at the newest estimate, and the lags of its position and velocity
    over the last `c.window_s` (a dash: the vehicle did not move enough to tell)."""
    t = Text("  est−truth", "dim")
    pos_mm = None if c.position_error_m is None else c.position_error_m * 1e3
    t.append(f"{num(pos_mm, 6, 1)} mm", "bold")
    t.append(f"{num(c.velocity_error_m_s, 6, 3)} m/s", "bold")
    t.append("  lag p ", "dim")
    t.append(ms(c.lag_s, 1, 1), "bold" if c.lag_s is not None else "dim")
    t.append(" v ", "dim")
    t.append(ms(c.velocity_lag_s, 1, 1), "bold" if c.velocity_lag_s is not None else "dim")
    t.append(" ms", "dim")
    return t


def _row(p: tuple[float, float, float] | None, yaw: float | None) -> str:
    if p is None:
        return f"{DASH:>8}{DASH:>8}{DASH:>8}{DASH:>7}"
    return f"{num(p[0], 8)}{num(p[1], 8)}{num(p[2], 8)}{deg(yaw, 7)}"


def _yaw_err(v: VehicleView) -> float | None:
    if v.yaw is None:
        return None
    return math.atan2(math.sin(v.yaw_sp - v.yaw), math.cos(v.yaw_sp - v.yaw))


def _att(a: tuple[float, float, float] | None) -> str:
    if a is None:
        return f"{DASH:>7}{DASH:>8}{DASH:>7}"
    return f"{deg(a[0], 7)}{deg(a[1], 8)}{deg(a[2], 7)}"


class Section(Static):
    """A Static that only re-renders when its text actually changed."""

    _plain: str | None = None
    _spans: list[Span] | None = None

    def show(self, text: Text) -> None:
        if text.plain == self._plain and text.spans == self._spans:
            return
        # a re-layout of the whole screen only when the section's height changes
        layout = self._plain is None or text.plain.count("\n") != self._plain.count("\n")
        self._plain, self._spans = text.plain, list(text.spans)
        self.update(text, layout=layout)


class VehiclePanel(Vertical):
    """Link, Vehicle and Flight of one vehicle; `view` comes down from the app."""

    view: reactive[VehicleView | None] = reactive(None, always_update=True, layout=False)
    selected: reactive[bool] = reactive(False)

    def __init__(self, vehicle: str, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.vehicle = vehicle
        self.border_title = vehicle

    def compose(self) -> ComposeResult:
        yield Section(Text(f"waiting for {self.vehicle}…", "dim"), classes="link")
        yield Section("", classes="vehicle")
        yield Section("", classes="flight")

    def watch_selected(self, selected: bool) -> None:
        self.set_class(selected, "-selected")
        self.border_title = f"▶ {self.vehicle} ◀" if selected else self.vehicle

    def on_mount(self) -> None:
        # a view that came down before the sections were composed is shown once they are
        self.call_after_refresh(self._refresh_view)

    def _refresh_view(self) -> None:
        if self.view is not None:
            self.watch_view(self.view)

    def watch_view(self, v: VehicleView | None) -> None:
        if v is None:
            return
        try:
            link = self.query_one(".link", Section)
        except NoMatches:  # not composed yet (a snapshot raced the mount): on_mount shows it
            return
        faults = getattr(self.app, "faults", {}).get(self.vehicle, ())
        rate = v.mocap_rate_hz
        link.show(
            link_text(v.link, v.telemetry_age_s, v.mocap_age_s, mocap_rate_hz=rate, faults=faults)
        )
        self.query_one(".vehicle", Section).show(vehicle_text(v))
        self.query_one(".flight", Section).show(flight_text(v))
        fs = (v.failsafe or "NONE").upper()
        self.set_class(v.link.state == "lost", "-lost")
        self.set_class(fs != "NONE", "-failsafe")
        self.set_class(bool(v.armed), "-armed")
        self.set_class((v.vehicle_mode or "").upper() == "CALIBRATING", "-calibrating")
        stage = "" if v.schedule is None else f" · {v.schedule.stage}"
        self.border_subtitle = f"{v.station_mode}{stage}"
