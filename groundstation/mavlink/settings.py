"""The bridge's settings: its rates, and who may use it (`BridgeSettings`).

`bridge_settings(url, key_file, allow_remote)` is what the command line builds them with: it
parses the URL, refuses a bridge reachable beyond this machine unless `allow_remote`
(`groundstation.mavlink.exposure`), and loads the signing key file (refused when its group or
others may read it: `groundstation.keys`). With a key, every message from clients must be
signed with it (MAVLink 2 signing) and what the bridge sends is signed too.
"""

from __future__ import annotations

from dataclasses import dataclass

from groundstation.keys import Secret, key_path, load_key
from groundstation.mavlink.errors import MavlinkError
from groundstation.mavlink.exposure import check_exposure


@dataclass(frozen=True)
class BridgeSettings:
    """The bridge's rates [Hz] and access policy (`signing_key` None: no signing)."""

    heartbeat_hz: float = 1.0
    stream_hz: float = 10.0  # ATTITUDE, LOCAL_POSITION_NED
    status_hz: float = 1.0  # SYS_STATUS
    gcs_timeout_s: float = 3.0  # a client silent this long counts as gone (an event)
    signing_key: Secret | None = None  # require MAVLink 2 signing with this key
    allow_unsigned: bool = False  # with a key: accept unsigned messages too (migration only)
    replay_window_s: float = 60.0  # a new signed stream may be at most this old
    link_id: int = 1  # the signing link id of what the bridge sends
    allow_remote: bool = False  # the URL may reach beyond this machine
    warnings: tuple[str, ...] = ()  # for the operator's log at start (exposure)


def bridge_settings(
    url: str | None, key_file: str | None = None, *, allow_remote: bool = False
) -> BridgeSettings:
    """Settings for a bridge at `url` (see the module docstring; `key_file` a path or a key's
    name in the default directory); MavlinkError or KeyFileError (both ValueErrors, saying
    what to change) when it may not run so. No `url`: the defaults (no bridge)."""
    if url is None:
        if key_file is not None or allow_remote:
            raise MavlinkError("--mavlink-key and --mavlink-remote need --mavlink URL")
        return BridgeSettings()
    key = None if key_file is None else load_key(key_path(key_file)).secret
    warnings = check_exposure(url, allow_remote=allow_remote, signed=key is not None)
    return BridgeSettings(signing_key=key, allow_remote=allow_remote, warnings=tuple(warnings))
