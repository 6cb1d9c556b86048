"""The key file: its format, reading it (refusing loose permissions) and writing it (0600).

One format for every key quadlink holds: a vehicle's radio key (issue 16's authenticated v2
frames; the radio derives its MAC key with `Secret.subkey("radio")`) and the MAVLink bridge's
signing key (the key itself, as MAVProxy derives it from the passphrase). A key file is TOML
(read with the standard library's `tomllib`):

    # quadlink key file (groundstation keys new): a secret. Mode 0600; never commit it.
    format = "quadlink-key/1"
    name = "quad1"                  # the vehicle (or "mavlink"): letters, digits, - _ .
    created = "2026-12-17T05:52:00Z"
    passphrase = "…"                # optional; MAVProxy: `signing key PASSPHRASE`
    key = "…64 hex digits…"         # 32 bytes; = SHA-256(passphrase) when there is one

Reading refuses (KeyFileError, saying what to run): a missing or non-regular file, a file
that its group or others may read or write (`chmod 600 FILE`), one owned by another user, a
malformed one, one whose key is not SHA-256 of its passphrase. Nothing read from a key file is
ever put in an error message.
"""

from __future__ import annotations

import json
import os
import re
import stat
import tomllib
from dataclasses import dataclass
from pathlib import Path

from groundstation.keys.errors import KeyFileError
from groundstation.keys.secret import KEY_BYTES, Secret, check_passphrase

FORMAT = "quadlink-key/1"
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
HEADER = "# quadlink key file (groundstation keys new): a secret. Mode 0600; never commit it.\n"


@dataclass(frozen=True)
class KeyFile:
    """A key as its file holds it. Its repr shows the fingerprint only (`Secret`); the
    passphrase is kept out of repr too."""

    name: str
    secret: Secret
    created: str
    passphrase: str | None = None

    def __post_init__(self) -> None:
        check_name(self.name)

    def __repr__(self) -> str:
        return f"KeyFile(name={self.name!r}, {self.secret!r}, created={self.created!r})"

    def text(self) -> str:
        """The file's contents."""
        lines = [HEADER, f"format = {json.dumps(FORMAT)}\n", f"name = {json.dumps(self.name)}\n",
                 f"created = {json.dumps(self.created)}\n"]  # fmt: skip
        if self.passphrase is not None:
            lines.append(f"passphrase = {json.dumps(self.passphrase)}\n")
        lines.append(f'key = "{self.secret.reveal().hex()}"\n')
        return "".join(lines)


def check_name(name: str) -> str:
    """`name` if it can name a key (and its file); KeyFileError otherwise."""
    if not NAME_RE.match(name):
        raise KeyFileError(
            f"a key's name is letters, digits and - _ . (at most 64, starting with a letter or "
            f"digit), got {name!r}"
        )
    return name


def check_permissions(path: Path) -> os.stat_result:
    """The file's stat if only its owner (this user) may read and write it; KeyFileError
    saying what to run otherwise."""
    try:
        st = path.stat()
    except FileNotFoundError:
        raise KeyFileError(f"no key file {path} (make one: groundstation keys new NAME)") from None
    except OSError as e:
        raise KeyFileError(f"cannot read key file {path}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyFileError(f"key file {path} is not a regular file")
    mode = stat.S_IMODE(st.st_mode)
    if mode & 0o077:
        who = (
            "; ".join(
                f"{w} may " + " and ".join(a for a, b in (("read", 4), ("change", 2)) if m & b)
                for w, m in (("its group", (mode >> 3) & 7), ("others", mode & 7))
                if m & 6
            )
            or "its group or others may execute"
        )
        raise KeyFileError(
            f"key file {path} has mode {mode:04o}: {who} it, so it is "
            f"refused. Run `chmod 600 {path}` (and check who may have copied it)"
        )
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise KeyFileError(
            f"key file {path} belongs to user id {st.st_uid}, not to you ({os.getuid()}): "
            f"refused. Copy it to a file of your own with mode 0600"
        )
    return st


def load_key(path: str | os.PathLike[str]) -> KeyFile:
    """The key in `path` (see the module docstring for what is refused)."""
    p = Path(path).expanduser()
    check_permissions(p)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise KeyFileError(f"cannot read key file {p}: {e.strerror}") from None
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        raise KeyFileError(
            f"key file {p} is not a quadlink key file (TOML with format = {FORMAT!r})"
        ) from None
    if doc.get("format") != FORMAT:
        raise KeyFileError(f"key file {p}: format must be {FORMAT!r}")
    for fld in ("name", "created", "key"):
        if not isinstance(doc.get(fld), str):
            raise KeyFileError(f"key file {p}: {fld!r} is missing (a string)")
    try:
        key = bytes.fromhex(doc["key"])
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise KeyFileError(f"key file {p}: 'key' must be {2 * KEY_BYTES} hex digits")
    secret = Secret(key)
    passphrase = doc.get("passphrase")
    if passphrase is not None:
        if not isinstance(passphrase, str):
            raise KeyFileError(f"key file {p}: 'passphrase' must be a string")
        check_passphrase(passphrase)
        if Secret.from_passphrase(passphrase) != secret:
            raise KeyFileError(
                f"key file {p}: 'key' is not SHA-256 of 'passphrase' (MAVProxy would derive "
                "another key); remove one of them or make the key anew"
            )
    return KeyFile(check_name(doc["name"]), secret, doc["created"], passphrase)


def write_key(path: str | os.PathLike[str], key: KeyFile, *, force: bool = False) -> Path:
    """Write `key` to `path`, mode 0600 from its creation (its directory made 0700 if new);
    KeyFileError if it exists and not `force`. The path written."""
    p = Path(path).expanduser()
    try:
        p.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as e:
        raise KeyFileError(f"cannot make the key directory {p.parent}: {e.strerror}") from None
    flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | (0 if force else os.O_EXCL)
    try:
        fd = os.open(p, flags, 0o600)
    except FileExistsError:
        raise KeyFileError(
            f"key file {p} exists: it may be provisioned already. Keep it, or give --force "
            "to replace it (the vehicle and MAVProxy then need the new key)"
        ) from None
    except OSError as e:
        raise KeyFileError(f"cannot write key file {p}: {e.strerror}") from None
    try:
        os.fchmod(fd, 0o600)  # an existing file (--force) keeps its mode otherwise
        os.write(fd, key.text().encode("ascii"))
    finally:
        os.close(fd)
    return p
