"""Figures in the style of the thesis: x, y, z against time with set points, events marked.

`plot_positions` draws lockstep series; `plot_panels` draws what `groundstation.figures.data`
extracts from logs (position, attitude, link, motors; several runs overlaid).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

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
    if events:
        for te, text in events:
            axes[0].annotate(
                text,
                (te, 1.0),
                xycoords=("data", "axes fraction"),
                fontsize=7,
                rotation=90,
                va="top",
                ha="right",
                color="0.3",
            )
    axes[0].legend(loc="best", fontsize=7, ncol=2)
    axes[-1].set_xlabel("time [s]")
    if title:
        axes[0].set_title(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


MAX_EVENT_LABELS = 25  # more events are still marked, but not labelled


def plot_panels(
    panels: Sequence[Panel],
    out: Path,
    title: str = "",
    events: Sequence[tuple[float, str]] = (),
) -> Path:
    """Write a PNG of stacked panels (see `groundstation.figures.data`): one colour per line label
    stem (run and vehicle), commands dashed, events as dotted verticals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not any(p.lines for p in panels):
        raise ValueError("nothing to plot: the log has none of the streams this figure uses")
    n = max(1, len(panels))
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(8, 2.2 * n + 0.6), squeeze=False,
                             constrained_layout=True)  # fmt: skip
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    palette: dict[str, str] = {}
    for ax, panel in zip(axes[:, 0], panels, strict=False):
        for line in panel.lines:
            c = palette.setdefault(line.label, colors[len(palette) % len(colors)])
            ax.plot(line.t, line.y, color=c, lw=1.0 if line.dashed else 1.3,
                    ls="--" if line.dashed else "-", label=line.label)  # fmt: skip
        ax.set_ylabel(panel.ylabel)
        ax.grid(True, alpha=0.3)
        for te, _ in events:
            ax.axvline(te, color="0.4", lw=0.8, ls=":")
        if panel.lines:
            ax.legend(loc="best", fontsize=7)
    for te, text in list(events)[:MAX_EVENT_LABELS]:
        axes[0, 0].annotate(text[:60], (te, 1.0), xycoords=("data", "axes fraction"), fontsize=6,
                            rotation=90, va="top", ha="right", color="0.3")  # fmt: skip
    axes[-1, 0].set_xlabel("time [s]")
    if title:
        axes[0, 0].set_title(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
