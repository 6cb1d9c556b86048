"""The faults a vehicle is put through (`--emulate --fault`) are a line of its link panel."""

from __future__ import annotations

from groundstation.bus import LinkView
from groundstation.tui.widgets.vehicle_panel import link_text


def _link() -> LinkView:
    return LinkView("/tmp/links/quad1", "connected", "v2", 20.0, 10.0, 0, 0, 0.02, 0.03,
                    300.0, 150.0, 1920.0)  # fmt: skip


def test_the_link_panel_shows_the_faults_of_its_vehicle() -> None:
    text = link_text(_link(), 0.1, 0.1, faults=["loss 5%", "outage 30+3 s"]).plain
    assert text.splitlines()[-1] == "  faults loss 5% · outage 30+3 s"
    assert "faults" not in link_text(_link(), 0.1, 0.1).plain
