"""Pure formatting helpers: SI inside, degrees / ms / µs on screen, a dash for "unknown"."""

from __future__ import annotations

import math

from rich.text import Text

DASH = "—"


def num(value: float | None, width: int = 7, prec: int = 2) -> str:
    """`value` right-aligned in `width` with `prec` decimals, or a dash when unknown/non-finite."""
    if value is None or not math.isfinite(value):
        return DASH.rjust(width)
    text = f"{value:{width}.{prec}f}"
    return text.replace("-0." + "0" * prec, " 0." + "0" * prec) if prec else text


def deg(value_rad: float | None, width: int = 6, prec: int = 1) -> str:
    return num(None if value_rad is None else math.degrees(value_rad), width, prec)


def ms(value_s: float | None, width: int = 6, prec: int = 1) -> str:
    return num(None if value_s is None else value_s * 1e3, width, prec)


def bar(fraction: float, width: int) -> str:
    """A horizontal bar of eighth blocks, `fraction` of `width` cells filled (clamped to 0..1)."""
    if width <= 0:
        return ""
    f = min(max(fraction, 0.0), 1.0) if math.isfinite(fraction) else 1.0
    eighths = round(f * width * 8)
    full, rem = divmod(eighths, 8)
    partial = " ▏▎▍▌▋▊▉"[rem] if rem else ""
    return ("█" * full + partial).ljust(width, "·")[:width]


def load_style(fraction: float) -> str:
    """Colour for a load fraction: green under half, yellow under 80 %, red above."""
    if fraction < 0.5:
        return "green"
    if fraction < 0.8:
        return "yellow"
    return "bold red"


def pulse_bars(pulses_us: tuple[float, ...], lo: float = 1000.0, hi: float = 2000.0) -> str:
    """One vertical block per motor, scaled from `lo` (empty) to `hi` (full) µs."""
    blocks = " ▁▂▃▄▅▆▇█"
    out = []
    for p in pulses_us:
        f = (p - lo) / (hi - lo) if math.isfinite(p) else 0.0
        out.append(blocks[min(max(round(f * 8), 0), 8)])
    return "".join(out)


def kv(label: str, value: str, style: str = "") -> Text:
    """`label` dim, then `value` in `style`: the panels' basic building block."""
    return Text.assemble((label, "dim"), (value, style))
