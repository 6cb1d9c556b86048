"""Files a lockstep run writes besides its MCAP: the CSV of states and the PNG figure.

A run with contacts (a coupling scenario) gets the coupling figure
(`groundstation.figures.coupling`), the others the position figure (`plot_positions`); the
figures take plain data, built here (`figure_call`), so that a figure worker draws them.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from firmware_emu.scenarios.base import Recording
from groundstation.figures.coupling import event_style, plot_coupling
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


def figure_call(
    rec: Recording, path: Path, title: str
) -> tuple[Callable[..., Path], dict[str, Any]]:
    """What draws the run's PNG at ``path``: a function of `groundstation.figures` and its
    arguments, in plain data (they pickle without the emulator, for a figure worker)."""
    series = {}
    for name, vr in rec.vehicles.items():
        a = vr.arrays()
        series[name] = PositionSeries(a["t"], a["state"][:, :3], a["pos_sp"])
    t0 = rec.t_flight_start
    if rec.captures or not np.isnan(rec.coupling_detected_t):
        events = [(t - t0, msg) for t, msg in rec.events if t >= t0 and event_style(msg)]
        return plot_coupling, {"series": series, "out": path, "title": title, "events": events}
    events = [(t - t0, _short(msg)) for t, msg in rec.events if t >= t0 and _marked(msg)]
    kwargs = {"series": series, "out": path, "title": title, "events": events[:20]}
    return plot_positions, kwargs


def plot_recording(rec: Recording, path: Path, title: str) -> Path:
    """Draw the run's PNG in this process (`figure_call`)."""
    fn, kwargs = figure_call(rec, path, title)
    return fn(**kwargs)


_MARKS = ("push", "failsafe", "coupl", "capture", "kill", "gain", "land")


def _marked(msg: str) -> bool:
    return any(m in msg.lower() for m in _MARKS)


def _short(msg: str) -> str:
    return msg if len(msg) <= 40 else msg[:37] + "..."
