"""Figures in the style of the thesis: x, y, z against time with set points, events marked.

`plot_positions` draws lockstep series; `plot_panels` draws what `groundstation.figures.data`
extracts from logs (position, attitude, link, motors; several runs overlaid).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from groundstation.figures.data import Panel


@dataclass
class PositionSeries:
    """One vehicle's position and set point over time (SI units)."""

    t: np.ndarray  # [s]
    position: np.ndarray  # (n, 3) [m]
    setpoint: np.ndarray | None = None  # (n, 3) [m]
    events: Sequence[tuple[float, str]] = field(default_factory=tuple)


def plot_positions(
    series: Mapping[str, PositionSeries],
    out: Path,
    title: str = "",
    events: Sequence[tuple[float, str]] = (),
) -> Path:
    """Write a PNG with one panel per axis (x, y, z), every vehicle overlaid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, s) in enumerate(series.items()):
        c = colors[i % len(colors)]
        for ax, k, label in zip(axes, range(3), "xyz", strict=True):
            ax.plot(s.t, s.position[:, k], color=c, lw=1.4, label=f"{name} {label}")
            if s.setpoint is not None:
                ax.plot(s.t, s.setpoint[:, k], color=c, lw=1.0, ls="--", label=f"{name} set point")
    for ax, label in zip(axes, ("x [m]", "y [m]", "z [m]"), strict=True):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        for te, _ in events:
            ax.axvline(te, color="0.4", lw=0.8, ls=":")
    for te, text in events:
        label_event(axes[0], te, text, "0.3")
    return finish_figure(fig, axes, out, title, "time [s]")


def label_event(ax: Any, t: float, text: str, color: str) -> None:
    """An event's text, vertical, at the top of ``ax`` at x = ``t``."""
    ax.annotate(
        text,
        (t, 1.0),
        xycoords=("data", "axes fraction"),
        fontsize=7,
        rotation=90,
        va="top",
        ha="right",
        color=color,
    )


def finish_figure(fig: Any, axes: Sequence[Any], out: Path, title: str, xlabel: str) -> Path:
    """The stacked-axes figures' end: legend on top, x label below, title, PNG at 110 dpi."""
    import matplotlib.pyplot as plt

    axes[0].legend(loc="best", fontsize=7, ncol=2)
    axes[-1].set_xlabel(xlabel)
    if title:
        axes[0].set_title(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


MIN_LABEL_SPACING = 0.03  # event numbers closer than this (axes fraction) share a label
EVENT_LABEL_ROWS = 3  # staggered rows of event numbers above the top panel
MAX_EVENT_ROWS = 40  # lines of the events table (the rest: "… and N more")


def event_groups(
    events: Sequence[tuple[float, str]], xlim: tuple[float, float], min_spacing: float
) -> list[tuple[float, int, int]]:
    """Events numbered 1… in time order, grouped where their ticks are closer than
    `min_spacing` (a fraction of the x range): (x of the group's first event, first number,
    last number). Pure, for the labels and the tests."""
    span = max(xlim[1] - xlim[0], 1e-12)
    groups: list[tuple[float, int, int]] = []
    for i, (te, _) in enumerate(sorted(events, key=lambda e: e[0])):
        n = i + 1
        if groups and (te - groups[-1][0]) / span < min_spacing:
            x0, first, _ = groups[-1]
            groups[-1] = (x0, first, n)
        else:
            groups.append((te, n, n))
    return groups


def stagger(
    groups: Sequence[tuple[float, int, int]],
    xlim: tuple[float, float],
    widths: Sequence[float],
    rows: int,
) -> list[int | None]:
    """The row (0 = lowest) of each group's label so that labels in one row do not overlap;
    None: no room in any row (the tick and the table still show the event). `widths` are
    the labels' widths as a fraction of the x range."""
    span = max(xlim[1] - xlim[0], 1e-12)
    ends = [-1.0] * rows  # right edge of the last label in each row (axes fraction)
    out: list[int | None] = []
    for (x, _, _), w in zip(groups, widths, strict=True):
        f = (x - xlim[0]) / span
        left = f - w / 2
        row = next((r for r in range(rows) if left > ends[r]), None)
        if row is not None:
            ends[row] = f + w / 2 + 0.004
        out.append(row)
    return out


def _group_label(first: int, last: int) -> str:
    return str(first) if first == last else f"{first}–{last}"


def mark_events(fig: Any, axes: Sequence[Any], events: Sequence[tuple[float, str]],
                table_ax: Any | None) -> None:  # fmt: skip
    """Events readably: a faint dotted line through every panel, a short tick at the top of
    the first, its number above it (close events share one label, labels staggered in rows,
    none overlapping), and a numbered table of the events (time, text) in `table_ax`."""
    if not events:
        return
    top = axes[0]
    ordered = sorted(events, key=lambda e: e[0])
    for ax in axes:
        for te, _ in ordered:
            ax.axvline(te, color="0.6", lw=0.6, ls=":", zorder=0)
    xlim = top.get_xlim()  # after the lines: events outside the data widen it
    trans = top.get_xaxis_transform()  # x in data, y in axes fraction
    for te, _ in ordered:
        top.plot([te, te], [0.93, 1.0], transform=trans, color="0.25", lw=1.0, clip_on=False)
    groups = event_groups(ordered, xlim, MIN_LABEL_SPACING)
    fig_w_in = fig.get_size_inches()[0] * top.get_position().width
    char = 0.075 / max(fig_w_in, 1e-6)  # ~7 pt digits, as a fraction of the axis width
    labels = [_group_label(a, b) for _, a, b in groups]
    rows = stagger(groups, xlim, [char * (len(t) + 0.5) for t in labels], EVENT_LABEL_ROWS)
    for (x, _, _), text, row in zip(groups, labels, rows, strict=True):
        if row is None:
            continue
        top.annotate(text, (x, 1.0), xycoords=trans, xytext=(0, 2 + 9 * row),
                     textcoords="offset points", ha="center", va="bottom", fontsize=6.5,
                     color="0.15", annotation_clip=False)  # fmt: skip
    if table_ax is None:
        return
    table_ax.axis("off")
    two_columns = len(ordered) > 12
    room = 50 if two_columns else 110  # characters of text that fit a column
    lines = [
        f"{i + 1:>3} {te:8.2f} s  {text if len(text) <= room else text[: room - 1] + '…'}"
        for i, (te, text) in enumerate(ordered)
    ]
    if len(lines) > MAX_EVENT_ROWS:
        lines = [*lines[: MAX_EVENT_ROWS - 1], f"     … and {len(lines) - MAX_EVENT_ROWS + 1} more"]
    half = (len(lines) + 1) // 2 if two_columns else len(lines)
    for col, chunk in enumerate((lines[:half], lines[half:])):
        if chunk:
            table_ax.text(0.5 * col, 1.0, "\n".join(chunk), transform=table_ax.transAxes,
                          va="top", ha="left", family="monospace", fontsize=6.0)  # fmt: skip


def _table_height_in(n_events: int) -> float:
    n = min(n_events, MAX_EVENT_ROWS)
    rows = (n + 1) // 2 if n > 12 else n
    return 0.25 + 0.115 * rows if n_events else 0.0


def plot_panels(
    panels: Sequence[Panel],
    out: Path,
    title: str = "",
    events: Sequence[tuple[float, str]] = (),
) -> Path:
    """Write a PNG of stacked panels (see `groundstation.figures.data`): one colour per line label
    stem (run and vehicle), commands dashed, events numbered (`mark_events`) and listed in a
    table below the panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not any(p.lines for p in panels):
        raise ValueError("nothing to plot: the log has none of the streams this figure uses")
    n = max(1, len(panels))
    table_h = _table_height_in(len(events))
    heights = [2.2] * n + ([table_h] if events else [])
    fig, grid = plt.subplots(len(heights), 1, figsize=(8, sum(heights) + 0.9), squeeze=False,
                             constrained_layout=True,
                             gridspec_kw={"height_ratios": heights})  # fmt: skip
    axes = grid[:n]
    for ax in axes[1:, 0]:
        ax.sharex(axes[0, 0])
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    palette: dict[str, str] = {}
    for ax, panel in zip(axes[:, 0], panels, strict=False):
        for line in panel.lines:
            c = palette.setdefault(line.label, colors[len(palette) % len(colors)])
            ax.plot(line.t, line.y, color=c, lw=1.0 if line.dashed else 1.3,
                    ls="--" if line.dashed else "-", label=line.label)  # fmt: skip
        ax.set_ylabel(panel.ylabel)
        ax.grid(True, alpha=0.3)
        if panel.lines:
            ax.legend(loc="best", fontsize=7)
    for ax in axes[:-1, 0]:
        ax.tick_params(labelbottom=False)
    mark_events(fig, list(axes[:, 0]), events, grid[n, 0] if events else None)
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        axes[0, 0].set_title(title, pad=8 + (9 * EVENT_LABEL_ROWS if events else 0))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
