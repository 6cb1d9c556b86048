"""Errors of `firmware_emu.link`: one root, `LinkError`."""

from __future__ import annotations


class LinkError(ValueError):
    """Invalid link parameters or a call with time running backwards."""
