"""Closed by default, on real sockets: the bridge's URL stays on this machine unless
`--mavlink-remote`, warns when open without signing, binds where it says, and a udpout
bridge hears nobody but its peer; the command line refuses what it must, saying what to give."""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mav

from groundstation.cli.main import main
from groundstation.keys import new_key
from groundstation.mavlink import MavlinkError, MavlinkLink, bridge_settings, check_exposure
from groundstation.mavlink.exposure import is_loopback, parse_url
from groundstation.mavlink.signing import signing_stamp
from tests.support.processes import free_udp_port

ARM = mav.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)


def test_urls_parse_and_only_loopback_is_local() -> None:
    u = parse_url("udp:127.0.0.1:14550")
    assert (u.kind, u.host, u.port, u.loopback, u.listens) == ("udpin", "127.0.0.1", 14550,
                                                                True, True)  # fmt: skip
    assert parse_url("tcpin:[::1]:5760").loopback and parse_url("udpout:localhost:1").loopback
    assert parse_url("udpin:127.5.6.7:1").loopback
    for remote in ("0.0.0.0", "10.0.0.5", "gcs.lab", "::"):
        assert not is_loopback(remote)
    for bad in (
        "udpin:14550",
        "serial:/dev/ttyS0:57600",
        "udpout:h:0",
        "udpout:h:x",
        "udpbcast:h:1",
    ):
        with pytest.raises(MavlinkError, match="must look like"):
            parse_url(bad)


def test_beyond_this_machine_needs_remote_and_without_a_key_is_warned_about() -> None:
    assert check_exposure("udpout:127.0.0.1:14550", allow_remote=False, signed=False) == []
    with pytest.raises(MavlinkError, match="--mavlink-remote") as e:
        check_exposure("udpin:0.0.0.0:14550", allow_remote=False, signed=True)
    assert "listens on 0.0.0.0:14550" in str(e.value)
    with pytest.raises(MavlinkError, match=r"talks to 10\.0\.0\.5:14550"):
        check_exposure("udpout:10.0.0.5:14550", allow_remote=False, signed=False)
    (w,) = check_exposure("udpin:0.0.0.0:14550", allow_remote=True, signed=False)
    assert "WITHOUT signing" in w and "--mavlink-key" in w
    assert check_exposure("udpin:0.0.0.0:14550", allow_remote=True, signed=True) == []
    with pytest.raises(MavlinkError, match="need --mavlink URL"):
        bridge_settings(None, "k.key")


def test_the_sockets_bind_where_the_url_says() -> None:
    port = free_udp_port()
    listen = MavlinkLink(f"udpin:127.0.0.1:{port}", [1])
    out = MavlinkLink(f"udpout:127.0.0.1:{port}", [1])
    try:
        assert listen.transport.sock is not None and out.transport.sock is not None
        assert listen.transport.sock.getsockname() == ("127.0.0.1", port)
        assert out.transport.sock.getsockname()[0] == "127.0.0.1"  # not every interface
    finally:
        listen.close()
        out.close()


def test_a_udpout_bridge_hears_its_peer_only_and_knows_each_senders_address() -> None:
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind(("127.0.0.1", 0))
    link = MavlinkLink(f"udpout:127.0.0.1:{peer.getsockname()[1]}", [1])
    try:
        link.send([(1, mav.MAVLink_heartbeat_message(2, 0, 0, 0, 0, 3))])
        data, bridge_addr = peer.recvfrom(1024)
        assert data[0] == 0xFD
        enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        stranger.sendto(bytes(ARM.pack(enc)), bridge_addr)  # the kernel drops it
        peer.sendto(bytes(ARM.pack(enc)), bridge_addr)
        got: list[tuple[str, str]] = []
        end = time.monotonic() + 3.0
        while not got and time.monotonic() < end:
            got = [(m.get_type(), src) for m, src in link.poll()]
            time.sleep(0.01)
        time.sleep(0.05)
        got += [(m.get_type(), src) for m, src in link.poll()]
        assert got == [("COMMAND_LONG", f"udp 127.0.0.1:{peer.getsockname()[1]}")]
    finally:
        link.close()
        peer.close()
        stranger.close()


def test_the_command_line_refuses_an_open_bridge_and_a_loose_key_saying_what_to_do(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["--port", "quad1=loop://", "--log", str(tmp_path / "gs.mcap")]
    assert main([*base, "--mavlink", "udpin:0.0.0.0:14550"]) == 2
    err = capsys.readouterr().err
    assert "--mavlink-remote" in err and "beyond this machine" in err
    keyfile, _ = new_key("mavlink", tmp_path)
    os.chmod(keyfile, 0o644)
    assert main([*base, "--mavlink", "udpin:127.0.0.1:14550", "--mavlink-key", str(keyfile)]) == 2
    assert f"chmod 600 {keyfile}" in capsys.readouterr().err
    assert main([*base, "--mavlink-key", str(keyfile)]) == 2
    assert "need --mavlink URL" in capsys.readouterr().err
    assert not (tmp_path / "gs.mcap").exists()  # refused before anything started


def test_tcpin_takes_a_client_and_names_it() -> None:
    port = free_udp_port()  # a free number for TCP too, almost always; bound at once below
    link = MavlinkLink(f"tcpin:127.0.0.1:{port}", [1])
    c = socket.create_connection(("127.0.0.1", port), timeout=2)
    try:
        enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        frame = bytes(ARM.pack(enc))
        c.sendall(frame[:7])  # a stream: a frame may arrive in pieces
        got: list[tuple[str, str]] = []
        end = time.monotonic() + 3.0
        sent_rest = False
        while not got and time.monotonic() < end:
            got = [(m.get_type(), src) for m, src in link.poll()]
            if not sent_rest:
                time.sleep(0.05)
                c.sendall(frame[7:])
                sent_rest = True
            time.sleep(0.01)
        assert got == [("COMMAND_LONG", f"tcp 127.0.0.1:{c.getsockname()[1]}")]
        link.send([(1, mav.MAVLink_heartbeat_message(2, 0, 0, 0, 0, 3))])
        assert c.recv(1024)[0] == 0xFD
    finally:
        c.close()
        link.close()


def test_a_signing_udpin_bridge_answers_only_senders_that_passed_the_check() -> None:
    from groundstation.keys import Secret
    from groundstation.mavlink import BridgeSettings, MavlinkEndpoint

    key = Secret.from_passphrase("only-those-who-know-it")
    port = free_udp_port()
    ep = MavlinkEndpoint(f"udpin:127.0.0.1:{port}", ["quad1"], BridgeSettings(signing_key=key))
    plain, signed = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    try:
        hb = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
        enc = mav.MAVLink(None, srcSystem=255, srcComponent=190)
        plain.sendto(bytes(hb.pack(enc)), ("127.0.0.1", port))
        enc.signing.secret_key = key.reveal()
        enc.signing.sign_outgoing = True
        enc.signing.timestamp = signing_stamp(time.time())
        signed.sendto(bytes(hb.pack(enc)), ("127.0.0.1", port))
        end = time.monotonic() + 3.0
        while not ep.bridge.clients and time.monotonic() < end:
            ep.receive(1.0)
            time.sleep(0.01)
        assert list(ep.bridge.clients) == [(255, 190)]  # the signed one
        ep.flush(1.0)  # HEARTBEAT, SYS_STATUS …
        signed.settimeout(2.0)
        assert signed.recv(1024)[0] == 0xFD
        plain.settimeout(0.3)
        with pytest.raises(TimeoutError):
            plain.recv(1024)
    finally:
        ep.close()
        plain.close()
        signed.close()


def test_the_key_may_be_named_and_is_then_found_in_the_default_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    _, key = new_key("mavlink")
    s = bridge_settings("udpin:127.0.0.1:14550", "mavlink")
    assert s.signing_key == key.secret and s.warnings == () and not s.allow_remote
    s = bridge_settings("udpin:0.0.0.0:14550", None, allow_remote=True)
    assert s.signing_key is None and "WITHOUT signing" in s.warnings[0]
