"""The names the parser offers as choices, without importing what they name.

Building the parser (and so `groundstation --help`) must not import `groundstation.figures`:
it pulls in numpy and, through `groundstation.mcaplog`, mcap. So the plot kinds are spelled out
here; tests/cli/test_startup.py checks that they are exactly `groundstation.figures.KINDS`,
tests/cli/test_refusals.py that the link presets are `firmware_emu.link.model.PRESETS`.
"""

from __future__ import annotations

PLOT_KINDS: tuple[str, ...] = ("position", "attitude", "link", "motors")
# `firmware_emu.link.model.PRESETS` (the ground station never imports firmware_emu; the test
# checks they are the same): refused by the parser, before the emulator starts
LINK_PRESETS: tuple[str, ...] = ("node-to-node", "broadcast", "perfect")
