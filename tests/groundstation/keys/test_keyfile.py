"""Key files on a real file system: made 0600 in a 0700 directory, read back, refused when
their group or others may read them (with the chmod to run), and their key the one MAVProxy
derives from the same passphrase (MAVProxy's own function)."""

from __future__ import annotations

import os
import pickle
import stat
from pathlib import Path

import pytest

from groundstation.cli.main import main
from groundstation.keys import KeyFileError, Secret, default_dir, key_path, load_key, new_key
from groundstation.keys.keyfile import KeyFile


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_a_new_key_is_0600_in_a_0700_directory_and_reads_back(tmp_path: Path) -> None:
    d = tmp_path / "keys"
    path, key = new_key("quad1", d, now=0.0)
    assert path == d / "quad1.key"
    assert mode(path) == 0o600 and mode(d) == 0o700
    back = load_key(path)
    assert back == key and back.secret == key.secret and back.created == "1970-01-01T00:00:00Z"
    assert key.passphrase is not None and len(key.passphrase) == 32
    other = new_key("quad2", d)[1]
    assert other.secret != key.secret and other.passphrase != key.passphrase


def test_the_key_is_what_mavproxy_derives_from_the_passphrase(tmp_path: Path) -> None:
    from MAVProxy.modules.mavproxy_signing import SigningModule

    _, key = new_key("mavlink", tmp_path)
    assert key.passphrase is not None
    theirs = SigningModule.passphrase_to_key(None, key.passphrase)  # MAVProxy's own code
    assert key.secret.reveal() == theirs
    _, mine = new_key("typed", tmp_path, passphrase="correct-horse-battery-staple")
    assert mine.secret.reveal() == SigningModule.passphrase_to_key(None, mine.passphrase)


@pytest.mark.parametrize("loose", [0o640, 0o604, 0o660, 0o644, 0o606])
def test_a_key_file_others_may_read_is_refused_with_the_chmod_to_run(
    tmp_path: Path, loose: int
) -> None:
    path, key = new_key("quad1", tmp_path)
    os.chmod(path, loose)
    with pytest.raises(KeyFileError) as e:
        load_key(path)
    msg = str(e.value)
    assert f"chmod 600 {path}" in msg and f"{loose:04o}" in msg
    assert key.secret.reveal().hex() not in msg and str(key.passphrase) not in msg
    os.chmod(path, 0o600)
    assert load_key(path) == key  # nothing lost: fixed, it loads


def test_an_existing_key_is_kept_unless_forced_and_forced_is_0600_again(tmp_path: Path) -> None:
    path, first = new_key("quad1", tmp_path)
    with pytest.raises(KeyFileError, match="exists"):
        new_key("quad1", tmp_path)
    assert load_key(path) == first
    os.chmod(path, 0o644)
    _, second = new_key("quad1", tmp_path, force=True)
    assert mode(path) == 0o600 and load_key(path) == second and second != first


@pytest.mark.parametrize(
    "text, why",
    [
        ("not = [toml", "not a quadlink key file"),
        ('format = "other/1"\n', "format must be"),
        ('format = "quadlink-key/1"\nname = "q"\ncreated = "x"\nkey = "abcd"\n', "64 hex"),
        ('format = "quadlink-key/1"\nname = "q"\ncreated = "x"\n', "'key' is missing"),
        ('format = "quadlink-key/1"\nname = "q"\ncreated = "x"\npassphrase = "aaaaaaaaaaaaaaaaa"'
         f'\nkey = "{"00" * 32}"\n', "not SHA-256 of 'passphrase'"),
    ],
)  # fmt: skip
def test_malformed_key_files_are_refused_saying_what_is_wrong(
    tmp_path: Path, text: str, why: str
) -> None:
    p = tmp_path / "bad.key"
    p.write_text(text)
    os.chmod(p, 0o600)
    with pytest.raises(KeyFileError, match=why):
        load_key(p)


def test_missing_and_non_regular_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(KeyFileError, match="keys new"):
        load_key(tmp_path / "none.key")
    d = tmp_path / "dir.key"
    d.mkdir(mode=0o700)
    with pytest.raises(KeyFileError, match="not a regular file"):
        load_key(d)


def test_secrets_never_show_their_bytes_in_repr_str_or_format_and_pickle_whole() -> None:
    s = Secret.from_passphrase("a-passphrase-of-some-length")
    k = KeyFile("quad1", s, "now", "a-passphrase-of-some-length")
    for shown in (repr(s), str(s), f"{s}", f"{s!r}", repr(k), str(k), repr([k])):
        assert s.reveal().hex() not in shown and "a-passphrase" not in shown
        assert s.fingerprint in shown
    assert pickle.loads(pickle.dumps(s)) == s
    assert s.subkey("radio") != s.subkey("mavlink") and len(s.subkey("radio")) == 16
    assert s.subkey("radio") != s.reveal()[:16]
    with pytest.raises(KeyFileError, match="letters, digits"):
        Secret.from_passphrase("has a space in it, sadly")


def test_names_and_paths_and_the_default_directory(monkeypatch: pytest.MonkeyPatch) -> None:
    assert default_dir({"HOME": "/home/op"}) == Path("/home/op/.config/quadlink/keys")
    assert default_dir({"XDG_CONFIG_HOME": "/x", "HOME": "/h"}) == Path("/x/quadlink/keys")
    monkeypatch.setenv("XDG_CONFIG_HOME", "/cfg")
    assert key_path("quad1") == Path("/cfg/quadlink/keys/quad1.key")
    assert key_path("./my.key") == Path("my.key") and key_path("a/b") == Path("a/b")
    for bad in ("..", "bad name", "-x", "q" * 65):
        with pytest.raises(KeyFileError, match="name"):
            key_path(bad)
        with pytest.raises(KeyFileError, match="name"):
            KeyFile(bad, Secret(bytes(32)), "now")


def test_keys_new_writes_the_file_and_prints_both_provisioning_steps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "cfg"))
    assert main(["keys", "new", "quad1"]) == 0
    out = capsys.readouterr().out
    path = tmp_path / "cfg" / "quadlink" / "keys" / "quad1.key"
    key = load_key(path)
    assert str(path) in out and mode(path) == 0o600
    assert "groundstation keys provision quad1 --dir" in out
    assert f"signing key {key.passphrase}" in out and f"--mavlink-key {path}" in out
    assert key.secret.reveal().hex() not in out  # the passphrase is shown, the raw key never
    assert main(["keys", "new", "quad1"]) == 2  # exists: refused, kept
    assert "exists" in capsys.readouterr().err and load_key(path) == key
    assert main(["keys", "show", "quad1"]) == 0
    shown = capsys.readouterr().out
    assert key.secret.fingerprint in shown and str(key.passphrase) not in shown
    assert main(["keys", "show", str(path), "--passphrase"]) == 0
    assert str(key.passphrase) in capsys.readouterr().out
    assert main(["keys", "provision", "quad1", "--port", "/dev/ttyUSB0"]) == 0
    assert "-P /dev/ttyUSB0" in capsys.readouterr().out  # the avrdude step (test_provision.py)
    os.chmod(path, 0o644)
    assert main(["keys", "show", "quad1"]) == 2
    assert f"chmod 600 {path}" in capsys.readouterr().err
