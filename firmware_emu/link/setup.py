"""firmware_emu.link.setup."""

from __future__ import annotations

from dataclasses import dataclass

from firmware_emu.link.params import PRESETS, LinkParams


@dataclass(frozen=True)
class LinkSetup:
    """Which wire and which radio a lockstep run uses for every vehicle."""

    protocol: str = "v2"  # "v1" | "v2"
    preset: str = "node-to-node"  # a firmware_emu.link.model.PRESETS name
    params: LinkParams | None = None  # overrides the preset when given

    def link_params(self) -> LinkParams:
        if self.params is not None:
            return self.params
        try:
            return PRESETS[self.preset]
        except KeyError:
            raise KeyError(
                f"unknown link preset {self.preset!r}; known: {sorted(PRESETS)}"
            ) from None
