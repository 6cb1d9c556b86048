"""groundstation.mcaplog.errors."""

from __future__ import annotations


class McapLogError(Exception):
    """Root error of `groundstation.mcaplog`."""
