"""MAVLink 2 signing on what clients send, pure, on frames that pymavlink itself signs: the
right key passes, unsigned, wrong-key, bit-flipped, replayed and stale frames are refused and
counted, and the bridge hands nothing of a refused command to the runtime (explicit times)."""

from __future__ import annotations

import random
from typing import Any

from pymavlink.dialects.v20 import common as mav

from groundstation.bus import VehicleAction
from groundstation.keys import Secret
from groundstation.mavlink.bridge import MavlinkBridge
from groundstation.mavlink.settings import BridgeSettings
from groundstation.mavlink.signing import STAMP_HZ, SigningPolicy, signing_stamp

KEY = Secret.from_passphrase("the-operators-passphrase-1")
WRONG = Secret.from_passphrase("somebody-elses-passphrase")
NOW = signing_stamp(1_800_000_000.0)


def client(key: Secret | None, stamp: int = NOW, link_id: int = 3) -> Any:
    enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    if key is not None:
        enc.signing.secret_key = key.reveal()
        enc.signing.sign_outgoing = True
        enc.signing.link_id = link_id
        enc.signing.timestamp = stamp
    return enc


def arm(enc: Any, sysid: int = 1) -> bytes:
    m = mav.MAVLink_command_long_message(sysid, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0,
                                         0, 0, 0, 0, 0)  # fmt: skip
    return bytes(m.pack(enc))


def parsed(frame: bytes) -> Any:
    p = mav.MAVLink(None)
    p.robust_parsing = True
    (m,) = p.parse_buffer(frame)
    return m


def test_the_right_key_passes_and_everything_else_is_refused_with_its_reason() -> None:
    pol = SigningPolicy(KEY)
    good = client(KEY)
    assert pol.check(arm(good), NOW).reason == "signed"
    assert pol.check(arm(good), NOW).reason == "signed"  # the next timestamp
    assert pol.check(arm(client(None)), NOW).reason == "unsigned"
    assert pol.check(arm(client(WRONG)), NOW).reason == "bad signature"
    frame = arm(good)
    assert pol.check(frame, NOW).ok
    assert pol.check(frame, NOW).reason == "replayed"  # the same bytes again
    assert pol.check(frame, NOW + 10 * STAMP_HZ).reason == "replayed"
    old = arm(client(KEY, stamp=NOW - 61 * STAMP_HZ, link_id=9))  # a new stream, a recording
    assert pol.check(old, NOW).reason == "stale"
    assert pol.counts == {"signed": 3, "unsigned": 1, "bad signature": 1, "replayed": 2,
                          "stale": 1}  # fmt: skip
    assert pol.refused() == 5


def test_bit_flipped_and_random_signatures_never_pass() -> None:
    rng = random.Random(16)
    pol = SigningPolicy(KEY)
    enc = client(KEY)
    accepted = 0
    for i in range(2000):
        frame = bytearray(arm(enc))
        if i % 2:
            frame[rng.randrange(len(frame))] ^= 1 << rng.randrange(8)  # one bit flipped
        else:
            frame[-6:] = rng.randbytes(6)  # a random MAC
        accepted += pol.check(bytes(frame), NOW).ok
    assert accepted == 0
    assert pol.check(arm(enc), NOW).ok  # the genuine stream still passes after it all


def test_a_forged_frame_from_the_future_does_not_lock_out_the_genuine_stream() -> None:
    """pymavlink's own check moves the stream's timestamp before checking the signature: one
    forged frame stamped in the future then makes every genuine frame 'old'. Not here."""
    pol = SigningPolicy(KEY)
    enc = client(KEY)
    assert pol.check(arm(enc), NOW).ok
    forged = bytearray(arm(client(WRONG, stamp=NOW + 3600 * STAMP_HZ)))  # same stream key
    assert pol.check(bytes(forged), NOW).reason == "bad signature"
    assert pol.check(arm(enc), NOW).ok
    theirs = mav.MAVLink(None)  # pymavlink's parser with the key: locked out by one forgery
    theirs.signing.secret_key = KEY.reveal()
    theirs.signing.timestamp = NOW
    theirs.robust_parsing = True
    enc2 = client(KEY)

    def kinds(frame: bytes) -> list[str]:
        return [m.get_type() for m in theirs.parse_buffer(frame) or []]

    assert kinds(arm(enc2)) == ["COMMAND_LONG"]
    assert kinds(arm(client(WRONG, stamp=NOW + 3600 * STAMP_HZ))) == ["BAD_DATA"]
    assert kinds(arm(enc2)) == ["BAD_DATA"]  # the genuine stream, locked out


def bridge(**kw: Any) -> MavlinkBridge:
    return MavlinkBridge(["quad1", "quad2"], BridgeSettings(signing_key=KEY, **kw))


def test_the_bridge_hands_only_signed_commands_to_the_runtime_and_logs_each_refusal() -> None:
    b = bridge()
    notes = b.take_notes(0.0)
    assert any("signing required" in n and KEY.fingerprint in n for n in notes)
    assert b.on_message(1.0, parsed(arm(client(None))), "udp 10.1.2.3:5000", NOW) == []
    assert b.on_message(1.0, parsed(arm(client(WRONG))), "udp 10.1.2.3:5000", NOW) == []
    enc = client(KEY)
    frame = arm(enc)
    assert b.on_message(1.1, parsed(frame), "udp 127.0.0.1:4000", NOW) == [
        VehicleAction("quad1", "arm")
    ]
    assert b.on_message(1.2, parsed(frame), "udp 10.9.9.9:6000", NOW) == []  # replayed
    notes = b.take_notes(1.3)
    assert any("COMPONENT_ARM_DISARM" in n and "refused: unsigned" in n
               and "udp 10.1.2.3:5000" in n for n in notes)  # fmt: skip
    assert any("refused: bad signature" in n for n in notes)
    assert any("arm quad1" in n and "asked" in n and "udp 127.0.0.1:4000" in n for n in notes)
    assert any("refused: replayed" in n and "udp 10.9.9.9:6000" in n for n in notes)
    assert b.signing is not None and b.signing.refused() == 3
    assert not of_type(b.poll(1.3), "COMMAND_ACK")  # a refused frame gets no answer at all


def test_unsigned_may_be_allowed_explicitly_and_no_key_means_no_check() -> None:
    assert bridge(allow_unsigned=True).on_message(1.0, parsed(arm(client(None))), "x", NOW)
    plain = MavlinkBridge(["quad1"])
    assert plain.signing is None
    assert plain.on_message(1.0, parsed(arm(client(None))), "x", NOW)


def test_setup_signing_is_refused_and_its_key_never_logged() -> None:
    b = MavlinkBridge(["quad1"])  # even without signing: keys are not set over MAVLink
    secret = list(WRONG.reveal())
    m = parsed(bytes(mav.MAVLink_setup_signing_message(1, 1, secret, NOW).pack(client(None))))
    assert b.on_message(1.0, m, "udp 127.0.0.1:1", NOW) == []
    notes = "\n".join(b.take_notes(1.0))
    assert "SETUP_SIGNING" in notes and "refused" in notes
    assert WRONG.reveal().hex() not in notes and str(secret[:4])[1:-1] not in notes


def test_a_flood_of_refusals_is_logged_bounded_and_counted() -> None:
    b = bridge()
    enc = client(None)
    for i in range(1000):
        b.on_message(1.0 + i * 1e-4, parsed(arm(enc)), "udp 10.0.0.66:1234", NOW)
    b.on_message(1.0, parsed(arm(client(KEY))), "udp 127.0.0.1:4000", NOW)  # another source
    lines = b.take_notes(2.5)
    flood = [n for n in lines if "10.0.0.66" in n]
    assert len(flood) == 11  # 10 written, then one summary
    assert "990 more from udp 10.0.0.66:1234 within 1 s: refused unsigned ×990" in flood[-1]
    assert any("127.0.0.1:4000" in n and "asked" in n for n in lines)
    assert b.signing is not None and b.signing.counts["unsigned"] == 1000


def of_type(out: list[Any], kind: str) -> list[Any]:
    return [m for _, m in out if m.get_type() == kind]
