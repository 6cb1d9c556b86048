"""Errors of `groundstation.control`: one root, `ControlError`."""

from __future__ import annotations


class ControlError(ValueError):
    """Root error of `groundstation.control` (bad parameters or non-finite inputs)."""
