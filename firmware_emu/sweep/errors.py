"""The sweep package's errors: one root, `SweepError`."""

from __future__ import annotations


class SweepError(Exception):
    """Root of the sweep package's errors."""


class SpecError(SweepError):
    """A sweep or tune spec that cannot run: where (``line``, 1-based, 0 if unknown) and why."""

    def __init__(self, path: str, line: int, reason: str) -> None:
        self.path = path
        self.line = line
        self.reason = reason
        where = f"{path}:{line}" if line else path
        super().__init__(f"{where}: {reason}")


class TableError(SweepError):
    """A results table that cannot be read or extended (wrong columns, not a sweep table)."""
