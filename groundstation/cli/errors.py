"""Errors of `groundstation.cli`: one root, `UsageError`."""

from __future__ import annotations


class UsageError(ValueError):
    """A command line that cannot be run as given; the message says what to change."""
