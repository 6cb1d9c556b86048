"""replay.tracks: the series of each vehicle gathered from logged messages (truth, estimates,
motion capture at its stamps), and the truth tracks built on them, on messages whose values,
times and clock offset are known."""

from __future__ import annotations

import numpy as np
import pytest

from groundstation.mcaplog.payloads import pose_in_frame
from groundstation.mcaplog.reader import LoggedMessage
from groundstation.replay.tracks import VehicleSeries, truth_tracks, vehicle_series

OFFSET_S = 0.48  # the emulator's clock runs this far ahead of the station's
TRANSPORT_S = 0.004  # a mocap frame is logged this long after its capture stamp


def _xyz(v: np.ndarray) -> dict[str, float]:
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _p(t: np.ndarray) -> np.ndarray:
    return np.stack([0.5 * np.sin(np.pi * t), 0.3 * np.cos(0.6 * np.pi * t), 1.0 + 0.1 * t], -1)


def _v(t: np.ndarray) -> np.ndarray:
    return np.stack([0.5 * np.pi * np.cos(np.pi * t), -0.18 * np.pi * np.sin(0.6 * np.pi * t),
                     np.full_like(t, 0.1)], -1)  # fmt: skip


def _ns(t: float) -> int:
    return round(t * 1e9)


def _emulator(name: str, duration_s: float = 8.0) -> list[LoggedMessage]:
    """Its truth at 100 Hz on the emulator's clock."""
    t = np.arange(0.0, duration_s, 0.01) + OFFSET_S
    return [LoggedMessage(f"/{name}/truth/state", _ns(tk), {"position": _xyz(p), "velocity":
                          _xyz(v)}, "quadlink.VehicleState")
            for tk, p, v in zip(t, _p(t - OFFSET_S), _v(t - OFFSET_S), strict=True)]  # fmt: skip


def _station(name: str, duration_s: float = 8.0) -> list[LoggedMessage]:
    """Its estimates at 20 Hz (30 mm off in x) and the motion capture it received at 100 Hz,
    stamped on its clock, logged TRANSPORT_S later."""
    out = []
    for tk in np.arange(0.0, duration_s, 0.01):
        pose = pose_in_frame(_ns(tk), tuple(_p(tk)), 0.0, 0.0, 0.0)
        out.append(LoggedMessage(f"/{name}/mocap/pose", _ns(tk + TRANSPORT_S), pose,
                                 "foxglove.PoseInFrame"))  # fmt: skip
    for tk in np.arange(0.013, duration_s, 0.05):
        est = {
            "position_estimate": _xyz(_p(tk) + np.array([0.03, 0, 0])),
            "velocity_estimate": _xyz(_v(tk)),
        }
        out.append(LoggedMessage(f"/{name}/station", _ns(tk), est, "quadlink.StationState"))
    return out


def test_vehicle_series_gathers_each_stream_of_each_vehicle() -> None:
    msgs = [*_emulator("quad1"), *_station("quad1"), *_station("quad2"), *_emulator("quad9")]
    msgs.append(LoggedMessage("/events", 0, {"message": "x"}, "foxglove.Log"))
    got = vehicle_series(msgs, ["quad1", "quad2", "quad3"])
    assert sorted(got) == ["quad1", "quad2"]  # quad9 is not asked for, quad3 not logged
    q1, q2 = got["quad1"], got["quad2"]
    assert q1.truth_p is not None and q1.truth_v is not None and len(q1.truth_p) == 800
    assert q1.truth_p.t[0] == pytest.approx(OFFSET_S)
    np.testing.assert_allclose(q1.truth_p.x, _p(q1.truth_p.t - OFFSET_S), atol=1e-12)
    np.testing.assert_allclose(q1.truth_v.x, _v(q1.truth_v.t - OFFSET_S), atol=1e-12)
    assert q1.est_p is not None and q1.est_v is not None and len(q1.est_p) == 160
    np.testing.assert_allclose(q1.est_p.x - _p(q1.est_p.t), [[0.03, 0, 0]] * 160, atol=1e-12)
    # motion capture at its capture stamps, not at the (later) log times
    assert q1.mocap_p is not None and q1.mocap_p.t[1] == pytest.approx(0.01, abs=1e-9)
    assert q2 == VehicleSeries(est_p=q2.est_p, est_v=q2.est_v, mocap_p=q2.mocap_p)
    assert q2.truth_p is None and q2.mocap_p is not None


def test_truth_tracks_move_the_truth_onto_the_stations_clock() -> None:
    msgs = [*_emulator("quad1"), *_station("quad1"), *_station("quad2")]
    tracks = truth_tracks(msgs, ["quad1", "quad2"])
    assert sorted(tracks) == ["quad1"]  # quad2 has no truth
    tr = tracks["quad1"]
    assert tr.clock_offset_s == pytest.approx(-OFFSET_S, abs=1e-3)
    assert tr.truth_p.t[0] == pytest.approx(0.0, abs=1e-3)
    n = tr.numbers(6.0, window_s=2.0)
    assert n.position_error_m == pytest.approx(0.03, abs=2e-3)
    assert n.velocity_error_m_s == pytest.approx(0.0, abs=0.01)
    same = truth_tracks(msgs, ["quad1"], estimate_offset=False)["quad1"]
    assert same.clock_offset_s == 0.0 and same.truth_p.t[0] == pytest.approx(OFFSET_S)
