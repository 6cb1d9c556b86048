"""A live log in Foxglove: `groundstation --headless flights/two_vehicles.flight --emulate
--vehicles 2` end to end (the real emulator over ptys), then both of its logs, the ground
station's and the emulator's (`-emu`), carry the frame transforms and the scene, and every
Foxglove-named channel validates against Foxglove's published schemas (vendored, see
tests/support/foxglove_schemas/)."""

from __future__ import annotations

from pathlib import Path

import pytest

from groundstation.cli.main import main
from groundstation.mcaplog.reader import summary
from tests.groundstation.mcaplog.test_foxglove_official import check_foxglove_channels
from tests.support.paths import FLIGHTS

pytestmark = [pytest.mark.e2e, pytest.mark.slow]  # a headless flight on the real emulator


@pytest.mark.timeout(180)
def test_live_logs_carry_transforms_and_scene_valid_for_foxglove(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "gs.mcap"
    status = main(["--headless", str(FLIGHTS / "two_vehicles.flight"), "--emulate",
                   "--vehicles", "2", "--calibration-s", "1", "--log", str(log)])  # fmt: skip
    out = capsys.readouterr().out
    assert status == 0, out
    emu = tmp_path / "gs-emu.mcap"
    assert summary(log).complete and summary(emu).complete
    gs, truth = check_foxglove_channels(log), check_foxglove_channels(emu)
    for v in ("quad1", "quad2"):
        tfs = gs[f"/{v}/tf/estimate"]
        assert len(tfs) > 100
        assert {(t["parent_frame_id"], t["child_frame_id"]) for t in tfs} == {
            ("world", f"{v}/estimate")
        }
        assert any(t["translation"]["z"] > 0.5 for t in tfs)  # it flew
        (body,) = gs[f"/{v}/scene/body"]
        assert body["entities"][0]["frame_id"] == f"{v}/estimate"
        assert gs[f"/{v}/scene/setpoint"] and gs[f"/{v}/mocap/pose"]
        ttf = truth[f"/{v}/tf/truth"]
        assert len(ttf) > 100 and ttf[-1]["child_frame_id"] == f"{v}/truth"
        assert truth[f"/{v}/scene/body"][0]["entities"][0]["frame_id"] == f"{v}/truth"
        assert truth[f"/{v}/truth/pose"]  # (live, the emulator sees no position set point:
        # the station's log draws it)
    (fence,) = gs["/scene/geofence"]
    assert fence["entities"][0]["frame_id"] == "world" and len(fence["entities"][0]["lines"]) == 1
    assert gs["/events"]
