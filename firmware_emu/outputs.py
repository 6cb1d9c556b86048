"""Files a lockstep run writes besides its MCAP: the CSV of states and the PNG figure."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from firmware_emu.scenarios.base import Recording
from groundstation.plots import PositionSeries, plot_positions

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
