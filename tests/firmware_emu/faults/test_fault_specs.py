"""`--fault` specs: what parses to what, what is refused (where and why), the windows they
make, and their effect on the real link model (loss measured within statistical bounds)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_emu.faults.errors import FaultSpecError
from firmware_emu.faults.link import faulted_link
from firmware_emu.faults.parse import parse_fault, parse_faults
from firmware_emu.faults.spec import Fault, FaultPlan, RandomWindows, Window, WindowClock
from firmware_emu.link.model import LinkModel
from firmware_emu.link.params import PRESETS

VEHICLES = ["quad1", "quad2"]


@pytest.mark.parametrize(
    ("text", "fault"),
    [
        ("loss=0.05", Fault("loss", None, 0.05, text="loss=0.05")),
        ("loss=5%", Fault("loss", None, 0.05, text="loss=5%")),
        ("loss=100%:quad2", Fault("loss", "quad2", 1.0, text="loss=100%:quad2")),
        ("ber=1e-4", Fault("ber", None, 1e-4, text="ber=1e-4")),
        ("latency=20ms±5ms", Fault("latency", None, 0.02, 0.005, text="latency=20ms±5ms")),
        ("latency=0.02+-0.005", Fault("latency", None, 0.02, 0.005, text="latency=0.02+-0.005")),
        ("latency=1s", Fault("latency", None, 1.0, 0.0, text="latency=1s")),
        (
            "outage@30s+3s:quad1",
            Fault("outage", "quad1", when=Window(30.0, 3.0), text="outage@30s+3s:quad1"),
        ),
        (
            "outage@1.5min+500ms:all",
            Fault("outage", None, when=Window(90.0, 0.5), text="outage@1.5min+500ms:all"),
        ),
        (
            "outage@~60s+2s",
            Fault("outage", None, when=RandomWindows(60.0, 2.0), text="outage@~60s+2s"),
        ),
        (
            "mocap-dropout@40s+2s:quad2",
            Fault(
                "mocap-dropout", "quad2", when=Window(40.0, 2.0), text="mocap-dropout@40s+2s:quad2"
            ),
        ),
        ("restart@60s", Fault("restart", when=Window(60.0), text="restart@60s")),
        ("  restart@60  ", Fault("restart", when=Window(60.0), text="restart@60")),
    ],
)
def test_valid_specs(text: str, fault: Fault) -> None:
    got = parse_fault(text)
    assert got.kind == fault.kind and got.target == fault.target and got.text == fault.text
    assert math.isclose(got.value, fault.value) and math.isclose(got.jitter_s, fault.jitter_s)
    assert got.when == fault.when


@pytest.mark.parametrize(
    ("text", "position", "reason"),
    [
        ("lose=5%", 0, "unknown fault kind 'lose'"),
        ("=5%", 0, "unknown fault kind '='"),
        ("loss", 4, "loss needs =VALUE"),
        ("loss=5", 5, "did you mean 5%?"),
        ("loss=-1", 5, "expected a probability"),
        ("loss=5%@3s", 7, "holds for the whole run"),
        ("ber=x", 4, "expected a probability"),
        ("latency=5ms±10ms", 8, "the jitter (10 ms) exceeds the latency"),
        ("latency=5ms±", 12, "expected a jitter"),
        ("outage", 6, "outage needs @WHEN"),
        ("outage=3s", 6, "outage takes no =VALUE"),
        ("outage@30s", 10, "expected +DURATION"),
        ("outage@30s+", 11, "expected a duration"),
        ("outage@30s+0s", 11, "the duration must be > 0"),
        ("outage@30h+3s", 9, "unknown unit 'h'; times are in ms, s or min"),
        ("outage@~0s+1s", 8, "the mean interval must be > 0"),
        ("outage@~60s", 11, "expected +MEAN_DURATION"),
        ("outage@30s+3s:", 14, "expected a vehicle's name"),
        ("outage@30s+3s:quad9", 14, "no vehicle 'quad9' here (vehicles: quad1, quad2, or all)"),
        ("restart@60s+1s", 11, "a restart takes no duration"),
        ("restart@0s", 10, "a restart must be after the start"),
        ("restart@~60s", 8, "not at random"),
        ("restart@60s:quad1", 11, "no :VEHICLE"),
        ("mocap-dropout@40s+2s;quad2", 20, "unexpected ';quad2'"),
    ],
)
def test_invalid_specs_say_where_and_why(text: str, position: int, reason: str) -> None:
    with pytest.raises(FaultSpecError) as e:
        parse_faults([text], VEHICLES)
    assert e.value.position == position, str(e.value)
    assert reason in e.value.reason, str(e.value)
    msg = str(e.value)
    assert msg.startswith(f"--fault {text.strip()!r}: at character {position + 1}: ")
    assert "\n    " + " " * position + "^" in msg  # the caret under the place
    assert "syntax: KIND[=VALUE][@WHEN][:VEHICLE]" in msg


def test_a_link_value_twice_is_refused_and_a_vehicles_own_wins() -> None:
    with pytest.raises(FaultSpecError, match="loss for every vehicle given twice"):
        parse_faults(["loss=1%", "loss=2%"])
    plan = parse_faults(["loss=1%", "loss=20%:quad2"], VEHICLES)
    loss1, loss2 = plan.link_value("loss", "quad1"), plan.link_value("loss", "quad2")
    assert loss1 is not None and loss1.value == pytest.approx(0.01)
    assert loss2 is not None and loss2.value == pytest.approx(0.2)


def test_refused_kinds_say_why() -> None:
    with pytest.raises(FaultSpecError, match="no emulator process"):
        parse_faults(["restart@5s"], refuse={"restart": "no emulator process here"})


def test_windows_timed_random_merged_and_shifted_by_a_restart() -> None:
    plan = parse_faults(["outage@10s+2s:quad1", "outage@11s+3s", "outage@~20s+1s:quad2"],
                        VEHICLES, seed=7)  # fmt: skip
    assert plan.windows("outage", "quad1", 100) == [(10.0, 14.0)]  # overlapping: merged
    w2 = plan.windows("outage", "quad2", 1000)
    assert w2[0] == (11.0, 14.0) or w2[0][0] < 11.0
    gaps = np.diff([a for a, _ in w2])
    assert 20 < len(w2) < 80  # ~1000 / 21 renewals
    assert 12 < float(np.mean(gaps)) < 32  # mean interval + duration ≈ 21 s
    assert plan.windows("outage", "quad2", 1000) == w2  # seeded: the same draw
    assert parse_faults(["outage@~20s+1s:quad2"], VEHICLES, seed=8).windows(
        "outage", "quad2", 1000
    ) != parse_faults(["outage@~20s+1s:quad2"], VEHICLES, seed=7).windows("outage", "quad2", 1000)
    later = FaultPlan(plan.faults, 7, offset_s=12.0)  # a restart at 12 s: time 0 again
    assert later.windows("outage", "quad1", 100) == [(0.0, 2.0)]
    restarts = parse_faults(["restart@5s", "restart@20s"])
    assert restarts.restarts() == [5.0, 20.0]
    assert restarts.shifted(5.0).restarts() == [15.0]


def test_window_clock() -> None:
    c = WindowClock([(1.0, 2.0), (3.0, 3.5)])
    got = [c.active(t) for t in (0.5, 1.0, 1.99, 2.0, 3.2, 3.5, 9.0)]
    assert got == [False, True, True, False, True, False, False]


def test_faults_map_onto_the_link_model() -> None:
    base = PRESETS["node-to-node"]
    plan = parse_faults(["loss=5%", "ber=1e-4:quad1", "latency=20ms±5ms", "outage@3s+1s:quad1"],
                        VEHICLES)  # fmt: skip
    p1, p2 = faulted_link(base, plan, "quad1", 60), faulted_link(base, plan, "quad2", 60)
    assert p1.loss_prob == p2.loss_prob == pytest.approx(0.05)
    assert p1.bit_error_rate == pytest.approx(1e-4) and p2.bit_error_rate == 0.0
    assert p1.base_latency_s == pytest.approx(0.015) and p1.jitter_s == pytest.approx(0.010)
    assert p1.outages == ((3.0, 4.0),) and p2.outages == ()
    assert p1.baud == base.baud and p1.packet_bytes == base.packet_bytes


def test_loss_and_outage_measured_on_the_link_model() -> None:
    """20 % loss: the packets lost outside the outage are 20 % within 4.5 σ; none delivered in
    the outage; the latency of delivered bytes within 15-25 ms plus the serial time."""
    plan = parse_faults(["loss=20%", "outage@10s+2s", "latency=20ms±5ms"])
    link = LinkModel(faulted_link(PRESETS["node-to-node"], plan, "quad1", 60),
                     np.random.default_rng(1))  # fmt: skip
    frame = bytes(16)
    delivered_in_outage = 0
    for k in range(2000):  # 20 Hz for 100 s: one 16-byte set point, one RF packet each
        t = k * 0.05
        link.send(t, frame)
        got = link.receive(t + 0.049)
        if 10.1 <= t < 11.9:
            delivered_in_outage += len(got)
    st = link.stats
    assert delivered_in_outage == 0
    n = st.packets - 40  # 40 packets sent in the outage
    lost = st.packets_lost - 40
    p = 0.2
    assert abs(lost / n - p) < 4.5 * math.sqrt(p * (1 - p) / n), (lost, n)
    mean = st.latency_mean_s
    assert 0.015 + 16 * 10 / 19200 < mean < 0.025 + 2 * 16 * 10 / 19200 + 0.003, mean


def test_random_outages_on_all_vehicles_are_shared_and_per_vehicle_ones_independent() -> None:
    """`outage@~…` on all vehicles: the same instants on each (a ground radio they share);
    one per vehicle: each radio its own windows, from the same seed."""
    shared = parse_faults(["outage@~20s+1s"], VEHICLES, seed=4)
    a, b = (shared.windows("outage", v, 600.0) for v in ("quad1", "quad2"))
    assert len(a) > 10 and a == b
    own = parse_faults(["outage@~20s+1s:quad1", "outage@~20s+1s:quad2"], VEHICLES, seed=4)
    c, d = (own.windows("outage", v, 600.0) for v in ("quad1", "quad2"))
    assert len(c) > 10 and len(d) > 10 and not set(c) & set(d)
