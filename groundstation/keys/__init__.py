"""Key handling: the secret keys that say who may command a vehicle.

One key file format (keyfile.py: TOML, mode 0600, refused when its group or others may read it,
with the `chmod 600 …` to run) for a vehicle's radio key (issue 16's authenticated frames) and
the MAVLink bridge's signing key. `Secret` (secret.py) holds the bytes so that they never reach a
log or the screen by accident: its repr is a fingerprint, `reveal()` is the one way to the bytes.
A key comes from a passphrase exactly as MAVProxy derives its signing key (SHA-256), so the
operator types the same passphrase into MAVProxy. store.py: the default directory
(`~/.config/quadlink/keys/`), names → paths, making a new key. The command line is
`groundstation keys new|show|provision` (groundstation.cli.keys). Errors: `KeyFileError`.
"""

from groundstation.keys.errors import KeyFileError
from groundstation.keys.keyfile import KeyFile, check_permissions, load_key, write_key
from groundstation.keys.secret import Secret
from groundstation.keys.store import default_dir, key_path, new_key, vehicle_keys

__all__ = [
    "KeyFile",
    "KeyFileError",
    "Secret",
    "check_permissions",
    "default_dir",
    "key_path",
    "load_key",
    "new_key",
    "vehicle_keys",
    "write_key",
]
