"""groundstation.scenarios.errors."""

from __future__ import annotations


class PairError(ValueError):
    """A pair file or pair option that cannot be used; the message says why."""


class ScenarioError(ValueError):
    """A scenario that cannot start now; the message says why."""
