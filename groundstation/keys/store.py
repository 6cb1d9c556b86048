"""Where key files live and how a new one is made.

The default directory is `$XDG_CONFIG_HOME/quadlink/keys/` (`~/.config/quadlink/keys/` when
XDG_CONFIG_HOME is unset), made 0700; `groundstation keys … --dir DIR` overrides it. A key
named NAME is `DIR/NAME.key`. `--mavlink-key` takes a path, or a bare name looked up there.

A new key comes from a new passphrase (`secrets.token_urlsafe`: 32 characters, 192 bits), so
that the same key can be typed into MAVProxy (`signing key PASSPHRASE`, SHA-256 of it), or
from the operator's own passphrase (an existing MAVProxy setup).
"""

from __future__ import annotations

import os
import secrets
import time
from collections.abc import Sequence
from pathlib import Path

from groundstation.keys.errors import KeyFileError
from groundstation.keys.keyfile import KeyFile, check_name, load_key, write_key
from groundstation.keys.secret import Secret, check_passphrase

SUFFIX = ".key"


def default_dir(environ: dict[str, str] | None = None) -> Path:
    """The default key directory (see the module docstring)."""
    env = os.environ if environ is None else environ
    base = env.get("XDG_CONFIG_HOME") or os.path.join(env.get("HOME", "~"), ".config")
    return Path(base).expanduser() / "quadlink" / "keys"


def key_path(name_or_path: str, directory: str | os.PathLike[str] | None = None) -> Path:
    """The key file a name or a path means: a path (it has a `/` or ends in .key) as given,
    else `DIR/NAME.key` in `directory` (default: `default_dir()`)."""
    if "/" in name_or_path or name_or_path.endswith(SUFFIX):
        return Path(name_or_path).expanduser()
    d = Path(directory).expanduser() if directory is not None else default_dir()
    return d / f"{check_name(name_or_path)}{SUFFIX}"


def new_passphrase() -> str:
    """A fresh passphrase (192 bits, URL-safe characters: one word for MAVProxy)."""
    return secrets.token_urlsafe(24)


def new_key(
    name: str,
    directory: str | os.PathLike[str] | None = None,
    *,
    passphrase: str | None = None,
    force: bool = False,
    now: float | None = None,
) -> tuple[Path, KeyFile]:
    """Make and write `name`'s key (0600); its path and the key."""
    check_name(name)
    phrase = check_passphrase(passphrase) if passphrase is not None else new_passphrase()
    created = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(now))
    key = KeyFile(name, Secret.from_passphrase(phrase), created, phrase)
    return write_key(key_path(name, directory), key, force=force), key


def vehicle_keys(specs: Sequence[str], names: Sequence[str]) -> dict[str, KeyFile]:
    """``--radio-key NAME=KEYFILE`` options → each vehicle's loaded key (KEYFILE a path or a
    key name, `key_path`). `KeyFileError` says what is wrong: the syntax, a vehicle that is
    not flown, one given twice, or the key file's own refusal (missing, loose permissions)."""
    out: dict[str, KeyFile] = {}
    for spec in specs:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise KeyFileError(f"--radio-key {spec!r}: give NAME=KEYFILE, e.g. quad1=quad1.key")
        if name not in names:
            raise KeyFileError(f"--radio-key {spec!r}: no vehicle {name!r} ({', '.join(names)})")
        if name in out:
            raise KeyFileError(f"--radio-key: {name} given twice")
        try:
            out[name] = load_key(key_path(path))
        except KeyFileError as e:
            raise KeyFileError(f"--radio-key {name}: {e}") from None
    return out
