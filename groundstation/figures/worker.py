"""A figure drawn in a process of its own, started before the figure's data exists.

Importing matplotlib (~0.6 s) and drawing a run's figure (~0.5 s) are most of what a
`firmware-emu sim` spends outside its loop, on one core of a machine that has two. A
`FigureWorker` started at the command's beginning (`python -m groundstation.figures.worker`)
imports matplotlib and the figure modules (`PRELOAD`) while the run flies; `render` then hands
it a drawing function and its arguments (pickled on the pipe: the function by its module and
name, so only plain data crosses) and returns at once, so the caller writes its CSV while the
PNG is drawn; `wait` returns the function's result, or raises `FigureError` with the worker's
traceback if the function raised.

A worker that is never given a job (a refused command, a run with nothing to draw) exits when
its stdin closes (`close`). One that cannot start, or dies without answering, is replaced by
drawing in the caller's process (said on ``warn``): a figure is never lost to its worker.
"""

from __future__ import annotations

import importlib
import os
import pickle
import subprocess
import sys
import traceback
from collections.abc import Callable, Sequence
from typing import IO, Any

from groundstation.figures.errors import FigureError

WAIT_TIMEOUT_S = 120.0  # a figure's render bound: a hung worker is an error, not a hang
# what the worker imports before its job: the figures (they import numpy, matplotlib on call)
PRELOAD = ("groundstation.figures.plots", "groundstation.figures.coupling")


class FigureWorker:
    """One job for one worker process: `start(target)`, `render(...)`, `wait()`; or `close()`."""

    def __init__(
        self, proc: subprocess.Popen[bytes] | None, warn: Callable[[str], None] | None = None
    ) -> None:
        self._proc = proc
        self._warn = warn
        self._job: tuple[Callable[..., Any], tuple[Any, ...], dict[str, Any]] | None = None
        self._inline: Any = None  # the result of a job drawn in this process
        self._drawn_inline = False

    @property
    def drawn_in_process(self) -> bool:
        """Whether the job was drawn here, the worker gone (said on ``warn``)."""
        return self._drawn_inline

    @classmethod
    def start(
        cls, preload: tuple[str, ...] = PRELOAD, warn: Callable[[str], None] | None = None
    ) -> FigureWorker:
        """Spawn the worker (it imports matplotlib and the ``preload`` modules now). ``warn``
        hears of a fallback to drawing in this process."""
        try:
            proc: subprocess.Popen[bytes] | None = subprocess.Popen(
                [sys.executable, "-m", "groundstation.figures.worker", *preload],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                env={**os.environ, "MPLBACKEND": "Agg"},
            )
        except OSError as e:
            if warn is not None:
                warn(f"figure worker did not start ({e})")
            proc = None
        return cls(proc, warn)

    def render(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        """Draw ``fn(*args, **kwargs)`` (a module-level function); returns before it is drawn
        (unless drawn here)."""
        if self._job is not None:
            raise FigureError("a FigureWorker takes one job")
        self._job = (fn, args, kwargs)
        proc = self._proc
        if proc is not None and proc.poll() is None:
            try:
                assert proc.stdin is not None
                proc.stdin.write(pickle.dumps(self._job, protocol=pickle.HIGHEST_PROTOCOL))
                _end_input(proc)
                return
            except OSError:  # it died between the poll and the write
                pass
        self._draw_here("it exited before the job")

    def wait(self, timeout_s: float = WAIT_TIMEOUT_S) -> Any:
        """The job's result once drawn; `FigureError` if the function raised, or if the worker
        did not finish within ``timeout_s``."""
        if self._job is None:
            raise FigureError("no figure job was given")
        proc = self._proc
        if proc is None:
            return self._inline
        try:
            out, err = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise FigureError(f"figure worker did not finish within {timeout_s:.0f} s") from None
        self._proc = None
        try:
            status, value = pickle.loads(out)
        except Exception:  # a worker that died wrote no (whole) answer
            tail = err.decode(errors="replace").strip()[-500:]
            self._draw_here(f"it exited with status {proc.returncode} without answering: {tail}")
            return self._inline
        if status != "ok":
            raise FigureError(f"figure worker failed:\n{value}")
        return value

    def close(self) -> None:
        """End a worker that was given no job (it exits at its stdin's end); idempotent."""
        proc = self._proc
        if proc is None or self._job is not None:
            return
        self._proc = None
        try:
            _end_input(proc)
            proc.communicate(timeout=10.0)
        except (OSError, subprocess.TimeoutExpired):
            proc.kill()
            proc.communicate()

    def _draw_here(self, why: str) -> None:
        assert self._job is not None
        proc, self._proc = self._proc, None
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.communicate()
        if self._warn is not None:
            self._warn(f"figure worker unavailable ({why}); drawing in this process")
        fn, args, kwargs = self._job
        self._inline = fn(*args, **kwargs)
        self._drawn_inline = True


def _end_input(proc: subprocess.Popen[bytes]) -> None:
    """Close the worker's stdin (its end of the job) so that `communicate` only reads."""
    if proc.stdin is not None:
        proc.stdin.close()
        proc.stdin = None  # communicate() would flush a closed pipe


def _serve(preload: Sequence[str], stdin: IO[bytes], stdout: IO[bytes]) -> int:
    """The worker's side: import matplotlib and ``preload``, take one job, answer
    ("ok", result) or ("error", traceback)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # the import is the point: done before the job

    for module in preload:
        importlib.import_module(module)
    data = stdin.read()
    if not data:  # closed without a job
        return 0
    answer: tuple[str, Any]
    try:
        fn, args, kwargs = pickle.loads(data)
        answer = ("ok", fn(*args, **kwargs))
    except Exception:  # every failure goes back to the caller
        answer = ("error", traceback.format_exc())
    stdout.write(pickle.dumps(answer, protocol=pickle.HIGHEST_PROTOCOL))
    stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(_serve(sys.argv[1:], sys.stdin.buffer, sys.stdout.buffer))
