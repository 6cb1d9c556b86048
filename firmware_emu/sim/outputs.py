"""Files a lockstep run writes besides its MCAP: the CSV of states and the PNG figure.

A run with contacts (a coupling scenario) gets its own figure: x, y, z of both vehicles with
their references, a fourth panel with the upper's position relative to the lower's, the
capture marked in red (failed contacts in orange, the ground station's detection in green,
gain-schedule switches and landings in grey).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from firmware_emu.scenarios.base import Recording
from groundstation.figures.plots import PositionSeries, plot_positions

CSV_HEADER = ("t_s", "vehicle", "x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad")


def write_states_csv(path: Path, series: dict[str, tuple[np.ndarray, np.ndarray]]) -> Path:
    """CSV of t, x, y, z, φ, θ, ψ per vehicle (SI, radians), one row per sample and vehicle.

    ``series`` maps a vehicle name to (t [s], states (n, ≥ 9)).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CSV_HEADER)
        for name, (t, st) in series.items():
            for ti, row in zip(t, st, strict=True):
                w.writerow([f"{ti:.4f}", name, *(f"{v:.9g}" for v in (*row[:3], *row[6:9]))])
    return path


def recording_series(rec: Recording) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    out = {}
    for name, vr in rec.vehicles.items():
        a = vr.arrays()
        out[name] = (a["t"], a["state"])
    return out


def plot_recording(rec: Recording, path: Path, title: str) -> Path:
    if rec.captures or not np.isnan(rec.coupling_detected_t):
        return plot_coupling(rec, path, title)
    series = {}
    for name, vr in rec.vehicles.items():
        a = vr.arrays()
        series[name] = PositionSeries(a["t"], a["state"][:, :3], a["pos_sp"])
    t0 = rec.t_flight_start
    events = [(t - t0, _short(msg)) for t, msg in rec.events if t >= t0 and _marked(msg)]
    return plot_positions(series, path, title=title, events=events[:20])


_MARKS = ("push", "failsafe", "coupl", "capture", "kill", "gain", "land")


def _marked(msg: str) -> bool:
    return any(m in msg.lower() for m in _MARKS)


def _short(msg: str) -> str:
    return msg if len(msg) <= 40 else msg[:37] + "..."


def _style(msg: str) -> tuple[str, str, str] | None:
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


def plot_coupling(rec: Recording, path: Path, title: str) -> Path:
    """x, y, z of every vehicle (with references) and the first two vehicles' offset."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    arrays = {n: vr.arrays() for n, vr in rec.vehicles.items()}
    for i, (name, a) in enumerate(arrays.items()):
        c = colors[i % len(colors)]
        for k, ax in enumerate(axes[:3]):
            ax.plot(a["t"], a["state"][:, k], color=c, lw=1.4, label=name)
            ax.plot(a["t"], a["pos_sp"][:, k], color=c, lw=0.9, ls="--", label=f"{name} ref")
    names = list(arrays)
    if len(names) >= 2:
        a, b = arrays[names[0]], arrays[names[1]]
        n = min(len(a["t"]), len(b["t"]))
        d = a["state"][:n, :3] - b["state"][:n, :3]
        for k, lab in enumerate("xyz"):
            axes[3].plot(a["t"][:n], d[:, k], lw=1.2, label=f"Δ{lab}")
        axes[3].set_ylabel(f"{names[0]} − {names[1]} [m]")
        axes[3].legend(loc="best", fontsize=7, ncol=3)
    for ax, label in zip(axes[:3], ("x [m]", "y [m]", "z [m]"), strict=True):
        ax.set_ylabel(label)
    t0 = rec.t_flight_start
    seen: set[str] = set()
    for t, msg in rec.events:
        st = _style(msg)
        if st is None or t < t0:
            continue
        color, ls, label = st
        for ax in axes:
            ax.axvline(t - t0, color=color, ls=ls, lw=1.2 if color == "tab:red" else 0.8)
        if label and label not in seen:
            seen.add(label)
            axes[0].annotate(
                label,
                (t - t0, 1.0),
                xycoords=("data", "axes fraction"),
                fontsize=7,
                rotation=90,
                va="top",
                ha="right",
                color=color,
            )
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7, ncol=2)
    axes[-1].set_xlabel("flight time [s]")
    if title:
        axes[0].set_title(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
