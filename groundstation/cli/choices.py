"""The names the parser offers as choices, without importing what they name.

Building the parser (and so `groundstation --help`) must not import `groundstation.figures`:
it pulls in numpy and, through `groundstation.mcaplog`, mcap. So the plot kinds are spelled out
here; tests/cli/test_startup.py checks that they are exactly `groundstation.figures.KINDS`.
"""

from __future__ import annotations

PLOT_KINDS: tuple[str, ...] = ("position", "attitude", "link", "motors")
