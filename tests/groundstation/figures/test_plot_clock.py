"""`groundstation plot GS.mcap GS-emu.mcap`: one clock (the logs' `clock` records, as replay), and
events marked readably (numbered ticks, no two labels overlapping, a table of the events)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from groundstation.cli.logs import plot_runs
from groundstation.figures.data import figure_panels
from groundstation.figures.plots import event_groups, mark_events, plot_panels, stagger
from groundstation.mcaplog.clock import CLOCK_METADATA, ClockOrigin
from groundstation.mcaplog.payloads import pose_in_frame, vehicle_state
from groundstation.mcaplog.writer import LogWriter

BOOT = "boot-a"
GS_ZERO_NS = 1_000_000_000_000
EMU_EARLIER_S = 0.3  # the emulator's clock started 0.3 s before the station's (as --emulate)


def _log(path: Path, origin_ns: int, write: object) -> None:
    with LogWriter(path) as w:
        w._writer.add_metadata(CLOCK_METADATA,
                               ClockOrigin(origin_ns, origin_ns, BOOT).metadata())  # fmt: skip
        write(w)  # type: ignore[operator]


def _step(t: float) -> float:
    return 1.0 if t >= 2.0 else 0.0  # the vehicle moves at wall time 2.0 s after GS's zero


def _logs(tmp_path: Path) -> tuple[Path, Path]:
    gs, emu = tmp_path / "gs.mcap", tmp_path / "gs-emu.mcap"

    def station(w: LogWriter) -> None:
        for k in range(400):
            t = k * 0.01
            tn = round(t * 1e9)
            w.write("/quad1/mocap/pose", tn, pose_in_frame(tn, (_step(t), 0.0, 1.0), 0, 0, 0))
        w.event(round(2.0e9), "quad1: moved (station)")

    def emulator(w: LogWriter) -> None:
        for k in range(400):
            t_emu = k * 0.01  # the emulator's own clock; wall = t_emu - 0.3 s after GS's zero
            x = _step(t_emu - EMU_EARLIER_S)
            zero = (0.0, 0.0, 0.0)
            state = vehicle_state(t_emu, (x, 0, 1), zero, zero, zero, (0,) * 4)
            w.write("/quad1/truth/state", round(t_emu * 1e9), state)

    _log(gs, GS_ZERO_NS, station)
    _log(emu, GS_ZERO_NS - round(EMU_EARLIER_S * 1e9), emulator)
    return gs, emu


def _step_time(t: np.ndarray, y: np.ndarray) -> float:
    return float(t[np.argmax(y > 0.5)])


def test_plot_puts_station_and_emulator_logs_on_one_clock(tmp_path: Path) -> None:
    gs, emu = _logs(tmp_path)
    runs = plot_runs([str(gs), str(emu)], [gs, emu])
    (x, _, _) = figure_panels("position", runs)
    lines = {line.label: line for line in x.lines}
    mocap, truth = lines["gs: quad1 mocap"], lines["gs-emu: quad1 truth"]
    # before: the truth's step drawn 0.3 s after the mocap's of the same motion
    assert _step_time(truth.t, truth.y) == pytest.approx(_step_time(mocap.t, mocap.y), abs=0.011)
    assert truth.t[0] == pytest.approx(-EMU_EARLIER_S)
    # a lockstep log (no clock record) stays as it is
    lock = tmp_path / "lock.mcap"
    with LogWriter(lock) as w:
        w.write("/quad1/mocap/pose", 5, pose_in_frame(5, (0, 0, 0), 0, 0, 0))
    (only,) = plot_runs([str(lock)], [lock])
    assert only.topics["/quad1/mocap/pose"][0].log_time_ns == 5


def test_event_labels_are_grouped_and_staggered_never_overlapping() -> None:
    events = [(10.0 + 0.01 * i, f"e{i}") for i in range(8)] + [(50.0, "a"), (50.5, "b")]
    events += [(70.0 + 1.5 * i, f"c{i}") for i in range(10)]
    groups = event_groups(events, (0.0, 100.0), 0.03)
    assert groups[0] == (10.0, 1, 8)  # eight events within 0.07 s share one label "1–8"
    assert groups[1] == (50.0, 9, 10)
    numbers = [n for g in groups for n in range(g[1], g[2] + 1)]
    assert numbers == list(range(1, len(events) + 1))  # every event numbered, in order
    widths = [0.05] * len(groups)  # wider than the spacing: neighbours must stagger
    rows = stagger(groups, (0.0, 100.0), widths, rows=3)
    placed: dict[int, list[tuple[float, float]]] = {}
    for (x, _, _), w, r in zip(groups, widths, rows, strict=True):
        if r is None:
            continue
        f = x / 100.0
        for a, b in placed.get(r, []):
            assert f + w / 2 <= a or f - w / 2 >= b, "two labels overlap in one row"
        placed.setdefault(r, []).append((f - w / 2, f + w / 2))
    assert len({r for r in rows if r is not None}) > 1  # close groups went to other rows


def test_plotted_labels_do_not_overlap_and_events_are_tabled(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    events = [(0.0, "link up quad1"), (0.0, "link up quad2"), (0.1, "telemetry")]
    events += [(5.6 + 0.05 * i, f"event {i} with a long text " * 3) for i in range(12)]
    events += [(9.5 + 0.3 * i, f"late {i}") for i in range(10)]
    fig, grid = plt.subplots(2, 1, figsize=(8, 5))
    grid[0].plot([0, 17], [0, 1])
    mark_events(fig, [grid[0]], events, grid[1])
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    labels = [a for a in grid[0].texts if a.get_text()[:1].isdigit()]
    boxes = [a.get_window_extent(renderer) for a in labels]
    assert len(boxes) >= 3
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not a.overlaps(b), "event labels overlap"
    table = "\n".join(t.get_text() for t in grid[1].texts)
    assert "  1 " in table and f"{len(events)} " in table and "late 9" in table
    plt.close(fig)
    # and through plot_panels, with the events table below the panels
    from groundstation.figures.data import Line, Panel

    panel = Panel("x [m]", [Line("x", np.array([0.0, 17.0]), np.array([0.0, 1.0]))])
    out = plot_panels([panel], tmp_path / "ev.png", "events", events)
    assert out.stat().st_size > 10_000
