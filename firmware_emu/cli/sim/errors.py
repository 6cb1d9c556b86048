"""Errors of `firmware_emu.cli.sim`: one root, `RefusedError`."""

from __future__ import annotations


class RefusedError(Exception):
    """A command line the sim refuses before running anything (exit code 2)."""
