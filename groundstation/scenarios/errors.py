"""Errors of `groundstation.scenarios`: one root, `ScenarioError`."""

from __future__ import annotations


class ScenarioError(ValueError):
    """A scenario that cannot start now; the message says why."""


class PairError(ScenarioError):
    """A pair file or pair option that cannot be used; the message says why."""
