"""Set-point entry for one vehicle: x, y, z [m] and yaw [deg], staged until "Update set points".

As in the thesis's GUI (fig 4.4) the fields are a staging area: typing or nudging changes the
staged set point only; the app's "Update set points" collects every vehicle's staged values and
sends one `SetTarget` per vehicle that changed. Non-numbers are refused here, inline; the
runtime's own refusals (geofence, altitude) come back as `RequestResult`s and are shown on the
same status line. While a vehicle has nothing staged, the fields follow its applied set point.
"""

from __future__ import annotations

import math

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.css.query import NoMatches
from textual.widgets import Input, Label, Static

from groundstation.bus import SetTarget
from groundstation.tui.messages import ApplyStaged

FIELDS = ("x", "y", "z", "yaw")
UNITS = {"x": "m", "y": "m", "z": "m", "yaw": "°"}


def parse_field(name: str, text: str) -> float:
    """The field's value in UI units, or ValueError with a message fit for the operator."""
    try:
        value = float(text.strip())
    except ValueError:
        raise ValueError(f"{name}: {text.strip() or 'empty'!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{name}: {text.strip()!r} is not a finite number")
    return value


def fmt_field(name: str, value: float) -> str:
    text = f"{value:.1f}" if name == "yaw" else f"{value:.2f}"
    return text.removeprefix("-") if float(text) == 0.0 else text  # no "-0.00"


class SetpointEntry(Vertical):
    """The staged set point of `vehicle`, its status line, and the logic to collect it."""

    def __init__(self, vehicle: str, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.vehicle = vehicle
        self.applied: tuple[float, float, float, float] | None = None  # x, y, z [m], yaw [deg]
        self.dirty = False  # the operator staged something not yet applied
        self.pending: SetTarget | None = None
        self._written: dict[str, str] = {}  # what we last wrote into each field ourselves

    def compose(self) -> ComposeResult:
        with Horizontal(classes="sp-row"):
            yield Label("SET POINT", classes="sp-title")
            for f in FIELDS:
                yield Label(f" {f}{UNITS[f]}" if f == "yaw" else f" {f}", classes="sp-label")
                yield Input(
                    placeholder="—",
                    id=f"sp-{f}",
                    classes="sp-input",
                    compact=True,
                    select_on_focus=True,
                )
        yield Static("", classes="sp-status")

    # ------------------------------------------------------------------ state down
    def set_applied(self, pos: tuple[float, float, float], yaw_rad: float) -> None:
        """The reference the fields follow while nothing is staged: the runtime's applied set
        point (or, in idle, the vehicle's pose; see `VehicleColumn.show`)."""
        applied = (pos[0], pos[1], pos[2], math.degrees(yaw_rad))
        if applied == self.applied:
            return
        self.applied = applied
        self._follow_applied()

    def on_mount(self) -> None:
        # a set point that came down before the fields were composed is shown once they are
        self.call_after_refresh(self._follow_applied)

    def _follow_applied(self) -> None:
        if self.applied is None:
            return
        try:
            fields = [self.field(f) for f in FIELDS]
        except NoMatches:  # not composed yet (a snapshot raced the mount): on_mount shows it
            return
        if not self.dirty:
            for f, inp, v in zip(FIELDS, fields, self.applied, strict=True):
                if not inp.has_focus:
                    self._write(f, v)
        self._show_staged()

    def field(self, name: str) -> Input:
        return self.query_one(f"#sp-{name}", Input)

    def _write(self, name: str, value: float) -> None:
        text = fmt_field(name, value)
        self._written[name] = text
        inp = self.field(name)
        if inp.value != text:
            inp.value = text
        inp.remove_class("-bad")

    # ------------------------------------------------------------------ operator input
    @on(Input.Changed, ".sp-input")
    def _changed(self, event: Input.Changed) -> None:
        name = (event.input.id or "").removeprefix("sp-")
        if self._written.get(name) == event.value:
            return  # our own write, not an edit
        self.dirty = True
        try:
            parse_field(name, event.value)
            event.input.remove_class("-bad")
            self.status("staged: u (Update set points) or Enter applies", "bold yellow")
        except ValueError as e:
            event.input.add_class("-bad")
            self.status(f"✗ {e}", "bold red")
        self._show_staged()

    @on(Input.Submitted, ".sp-input")
    def _submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.screen.set_focus(None)
        self.post_message(ApplyStaged())

    def nudge(self, name: str, delta: float) -> None:
        """Add `delta` (UI units) to the staged value of `name` (from the applied one if bad)."""
        try:
            base = parse_field(name, self.field(name).value)
        except ValueError:
            if self.applied is None:
                self.status("nothing to nudge yet: no set point from the runtime", "red")
                return
            base = self.applied[FIELDS.index(name)]
        new = round(base + delta, 6)
        if name == "z":
            new = max(new, 0.0)
        self.dirty = True
        self._write(name, new)
        self.status("staged: u (Update set points) or Enter applies", "bold yellow")
        self._show_staged()

    def collect(self) -> SetTarget | str | None:
        """The staged set point as a request, an error message, or None if nothing is staged."""
        values: list[float] = []
        errors: list[str] = []
        for f in FIELDS:
            inp = self.field(f)
            try:
                values.append(parse_field(f, inp.value))
                inp.remove_class("-bad")
            except ValueError as e:
                errors.append(str(e))
                inp.add_class("-bad")
        if errors:
            return "; ".join(errors)
        if not self.dirty:
            return None
        return SetTarget(self.vehicle, (values[0], values[1], values[2]), math.radians(values[3]))

    # ------------------------------------------------------------------ feedback
    def sent(self, request: SetTarget) -> None:
        self.pending = request
        p = request.position
        self.status(
            f"sent x {p[0]:.2f} y {p[1]:.2f} z {p[2]:.2f} yaw {math.degrees(request.yaw):.1f}° …",
            "yellow",
        )

    def result(self, request: SetTarget, ok: bool, message: str) -> None:
        if ok:
            if request == self.pending:
                self.dirty = False
                self.pending = None
            self.status("✓ applied" + (f": {message}" if message else ""), "green")
        else:
            self.dirty = True
            self.status(f"✗ refused by runtime: {message or 'no reason given'}", "bold red")
        self._show_staged()

    def refuse(self, message: str) -> None:
        self.status(f"✗ not sent: {message}", "bold red")

    def status(self, message: str, style: str = "") -> None:
        self.query_one(".sp-status", Static).update(Text(message, style), layout=False)

    @property
    def status_text(self) -> str:
        content = self.query_one(".sp-status", Static).content
        return content.plain if isinstance(content, Text) else str(content)

    def _show_staged(self) -> None:
        self.set_class(self.dirty, "-staged")
