"""The coupling figure: x, y, z of every vehicle with its reference, and the first two
vehicles' offset in a fourth panel; the capture in red, failed contacts in orange, the ground
station's detection in green, gain-schedule switches and landings in grey.

Plain data in (`PositionSeries` and events in flight time), so that it draws in a figure worker
(`groundstation.figures.worker`) that never imports the emulator.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from groundstation.figures.plots import PositionSeries, finish_figure, label_event


def event_style(msg: str) -> tuple[str, str, str] | None:
    """(colour, line style, label) of an event on the coupling figure, or None."""
    m = msg.lower()
    if m.startswith("capture failed"):
        return ("tab:orange", "--", "contact, no capture")
    if m.startswith("capture:"):
        return ("tab:red", "-", "capture")
    if "coupling detected" in m:
        return ("tab:green", ":", "detected (mocap)")
    if "gain schedule" in m or "landed" in m or "joint land" in m:
        return ("0.55", ":", "")
    return None


def plot_coupling(
    series: Mapping[str, PositionSeries],
    out: Path,
    title: str = "",
    events: Sequence[tuple[float, str]] = (),
) -> Path:
    """Write the PNG: ``series`` per vehicle (set points dashed), ``events`` (flight time, text)
    styled by `event_style` (the others are not drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, s) in enumerate(series.items()):
        c = colors[i % len(colors)]
        for k, ax in enumerate(axes[:3]):
            ax.plot(s.t, s.position[:, k], color=c, lw=1.4, label=name)
            if s.setpoint is not None:
                ax.plot(s.t, s.setpoint[:, k], color=c, lw=0.9, ls="--", label=f"{name} ref")
    names = list(series)
    if len(names) >= 2:
        a, b = series[names[0]], series[names[1]]
        n = min(len(a.t), len(b.t))
        d = a.position[:n, :3] - b.position[:n, :3]
        for k, lab in enumerate("xyz"):
            axes[3].plot(a.t[:n], d[:, k], lw=1.2, label=f"Δ{lab}")
        axes[3].set_ylabel(f"{names[0]} − {names[1]} [m]")
        axes[3].legend(loc="best", fontsize=7, ncol=3)
    for ax, label in zip(axes[:3], ("x [m]", "y [m]", "z [m]"), strict=True):
        ax.set_ylabel(label)
    seen: set[str] = set()
    for te, msg in events:
        st = event_style(msg)
        if st is None:
            continue
        color, ls, label = st
        for ax in axes:
            ax.axvline(te, color=color, ls=ls, lw=1.2 if color == "tab:red" else 0.8)
        if label and label not in seen:
            seen.add(label)
            label_event(axes[0], te, label, color)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return finish_figure(fig, axes, out, title, "flight time [s]")
