"""The tune package's errors: one root, `TuneError`."""

from __future__ import annotations


class TuneError(Exception):
    """Root of the tune package's errors (a spec's own errors are `sweep.SpecError`)."""


class StudyMismatchError(TuneError):
    """A stored study that belongs to another spec (other search space or objective)."""
