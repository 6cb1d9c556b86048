"""Errors of `groundstation.headless`: one root, `ScriptError`."""

from __future__ import annotations


class ScriptError(ValueError):
    """A script that does not parse; the message gives the line and what is expected."""
