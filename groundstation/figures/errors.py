"""The figures package's errors: one root, `FigureError`."""

from __future__ import annotations


class FigureError(RuntimeError):
    """A figure could not be drawn (by the figure worker: its traceback in the message)."""
