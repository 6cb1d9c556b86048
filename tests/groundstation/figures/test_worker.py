"""The figure worker (groundstation.figures.worker): a real `python -m` subprocess draws what
the caller would have drawn, byte for byte; a failure comes back with its traceback; a worker
gone before or during its job is replaced by drawing in process, and said."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from groundstation.figures.data import Panel
from groundstation.figures.errors import FigureError
from groundstation.figures.plots import PositionSeries, plot_panels, plot_positions
from groundstation.figures.worker import FigureWorker


def _series() -> dict[str, PositionSeries]:
    t = np.linspace(0.0, 5.0, 501)
    pos = np.column_stack([np.sin(t), np.cos(t), 1.0 + 0.1 * t])
    return {"quad1": PositionSeries(t, pos, pos + 0.05)}


def test_the_worker_draws_the_same_png_as_the_caller(tmp_path: Path) -> None:
    worker = FigureWorker.start()
    here = plot_positions(_series(), tmp_path / "here.png", title="t", events=[(2.0, "push")])
    worker.render(plot_positions, _series(), tmp_path / "there.png", title="t",
                  events=[(2.0, "push")])  # fmt: skip
    assert worker.wait() == tmp_path / "there.png"
    assert not worker.drawn_in_process
    assert (tmp_path / "there.png").read_bytes() == here.read_bytes()


def test_a_failing_figure_raises_with_the_workers_traceback(tmp_path: Path) -> None:
    worker = FigureWorker.start()
    worker.render(plot_panels, [Panel("x [m]")], tmp_path / "x.png")
    with pytest.raises(FigureError, match="nothing to plot"):
        worker.wait()
    assert not (tmp_path / "x.png").exists()


def test_a_worker_dead_before_its_job_is_replaced_by_drawing_here(tmp_path: Path) -> None:
    said: list[str] = []
    worker = FigureWorker.start(warn=said.append)
    proc = worker._proc
    assert proc is not None
    proc.kill()
    proc.wait(timeout=10)
    worker.render(plot_positions, _series(), tmp_path / "p.png")
    assert worker.wait() == tmp_path / "p.png"
    assert worker.drawn_in_process and (tmp_path / "p.png").stat().st_size > 10_000
    assert len(said) == 1 and "drawing in this process" in said[0]


def test_a_worker_killed_during_its_job_is_replaced_by_drawing_here() -> None:
    said: list[str] = []
    worker = FigureWorker.start(warn=said.append)
    worker.render(time.sleep, 0.2)  # a job long enough to be killed in
    proc = worker._proc
    assert proc is not None
    proc.kill()
    assert worker.wait() is None  # time.sleep's result, from this process
    assert worker.drawn_in_process
    assert "without answering" in said[0]


def test_a_worker_given_no_job_ends_on_close() -> None:
    worker = FigureWorker.start()
    proc = worker._proc
    assert proc is not None
    worker.close()
    assert proc.returncode == 0
    worker.close()  # idempotent
    with pytest.raises(FigureError, match="no figure job"):
        worker.wait()


def test_one_job_per_worker(tmp_path: Path) -> None:
    worker = FigureWorker.start()
    worker.render(plot_positions, _series(), tmp_path / "a.png")
    with pytest.raises(FigureError, match="one job"):
        worker.render(plot_positions, _series(), tmp_path / "b.png")
    worker.wait()
