"""The vehicle panel shows each vehicle's motion capture rate next to its age (issue 13)."""

from __future__ import annotations

import pytest

from groundstation.tui.app import QuadlinkApp
from groundstation.tui.scripted import ScriptedClient, link, snapshot, view
from groundstation.tui.widgets.fmt import DASH
from groundstation.tui.widgets.vehicle_panel import link_text
from tests.support.tui import screen_text, settle

SIZE = (120, 40)


@pytest.mark.asyncio
async def test_the_panel_shows_the_mocap_rate_next_to_its_age() -> None:
    v1 = view("quad1", mocap_age_s=0.01, mocap_rate_hz=99.6)
    v2 = view("quad2", link=link(url="/dev/pts/8"), mocap_age_s=0.8, mocap_rate_hz=12.0)
    client = ScriptedClient([snapshot(1.0, v1, v2)])
    app = QuadlinkApp(client, clock=lambda: 100.0)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        text = screen_text(app)
        assert "mocap 0.0 s @ 100 Hz" in text
        assert "mocap 0.8 s @ 12 Hz" in text
        # a newer view: the rate follows it (a dropout: no frame in the last second)
        client.push(
            snapshot(
                2.0,
                v1,
                view("quad2", link=link(url="/dev/pts/8"), mocap_age_s=1.5, mocap_rate_hz=0.0),
            )
        )
        await settle(pilot)
        assert "mocap 1.5 s @ 0 Hz" in screen_text(app)


def test_no_rate_is_a_dash_and_a_silent_feed_is_loud() -> None:
    # replay (the station record carries no rate) and before the first frame: a dash
    t = link_text(link(), 0.05, 0.01)
    assert f"mocap 0.0 s @ {DASH}" in t.plain
    t = link_text(link(), 0.05, 2.0, mocap_rate_hz=0.0)
    assert "@ 0 Hz" in t.plain
    start = t.plain.index("0 Hz")
    assert any(sp.start == start and sp.style == "bold red" for sp in t.spans)
    t = link_text(link(), 0.05, 0.01, mocap_rate_hz=100.0)
    start = t.plain.index("100 Hz")
    assert not any(sp.start == start and sp.style for sp in t.spans)
