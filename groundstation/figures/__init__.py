"""Figures from logs in the style of the thesis: panel data (pure) and their PNGs (matplotlib)."""

from groundstation.figures.data import KINDS, all_events, figure_panels, run_data
from groundstation.figures.plots import PositionSeries, plot_panels, plot_positions

__all__ = [
    "KINDS",
    "PositionSeries",
    "all_events",
    "figure_panels",
    "plot_panels",
    "plot_positions",
    "run_data",
]
