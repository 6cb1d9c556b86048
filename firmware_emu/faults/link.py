"""A `FaultPlan` mapped onto the XBee link model (`firmware_emu.link.model.LinkParams`). Pure.

loss → `loss_prob`, ber → `bit_error_rate`, latency D±J → `base_latency_s` = D − J and
`jitter_s` = 2J (the model's latency is base + U(0, jitter)), each replacing the preset's
value; outages, timed and random, become explicit `outages` windows drawn once per vehicle, so
that both directions of a vehicle's link are cut at the same times (the model's own random
outages would draw each direction apart).
"""

from __future__ import annotations

from dataclasses import replace

from firmware_emu.faults.spec import FaultPlan
from firmware_emu.link.params import LinkParams


def faulted_link(params: LinkParams, plan: FaultPlan, vehicle: str, horizon_s: float) -> LinkParams:
    """`params` with the faults on `vehicle`; random outages drawn up to `horizon_s` [s]."""
    out = params
    loss = plan.link_value("loss", vehicle)
    if loss is not None:
        out = replace(out, loss_prob=loss.value)
    ber = plan.link_value("ber", vehicle)
    if ber is not None:
        out = replace(out, bit_error_rate=ber.value)
    lat = plan.link_value("latency", vehicle)
    if lat is not None:
        out = replace(out, base_latency_s=lat.value - lat.jitter_s, jitter_s=2 * lat.jitter_s)
    windows = plan.windows("outage", vehicle, horizon_s)
    if windows:
        out = replace(out, outages=(*out.outages, *windows))
    return out
