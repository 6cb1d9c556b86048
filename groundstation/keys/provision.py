"""Provisioning a vehicle's radio key at flash time: the EEPROM image and the avrdude step.

The vehicle (ATmega2560) reads a 26-byte record from EEPROM address 0 at boot
(firmware/core/auth.h, firmware/board/keystore.h): "QLA1", the 16-byte radio key
(`groundstation.protocol.auth.radio_key`: derived from the key file and the vehicle's name),
the counter floor and a CRC. `eeprom_image` makes it; `intel_hex` writes it as the .eep file
avrdude flashes with ``-U eeprom:w:FILE:i``. `radio_encoder` is the ground's side of the same
key: the encoder that seals the vehicle's uplink. The floor is the ground's frame counter at
provisioning time (`auth.start_counter`), so no frame sent before the key was written is ever
accepted, even right after a reboot.

Why at flash time and not over the radio: a provisioning command on the radio would itself be
a command anyone on the channel can send (the unprovisioned vehicle has no key to check it
with); over USB it needs the board in hand, which is the physical condition, and avrdude over
USB is already how the firmware gets there. Intel HEX is hand-written (a dozen lines of a
fixed format; tests read it back with avr-objcopy) rather than a dependency.
"""

from __future__ import annotations

import calendar
import os
import time
from pathlib import Path
from typing import TYPE_CHECKING

from groundstation.keys.errors import KeyFileError
from groundstation.keys.keyfile import KeyFile, check_name

if TYPE_CHECKING:
    from groundstation.protocol.auth import AuthEncoder

AVRDUDE = "avrdude -p atmega2560 -c wiring -P {port} -b 115200 -D -U eeprom:w:{eep}:i"


def created_unix(key: KeyFile) -> float:
    """The key's creation time (its `created`, UTC) as Unix seconds."""
    try:
        return float(calendar.timegm(time.strptime(key.created, "%Y-%m-%dT%H:%M:%SZ")))
    except ValueError:
        raise KeyFileError(
            f"key {key.name}: 'created' is {key.created!r}, not YYYY-MM-DDTHH:MM:SSZ; the radio "
            "counter starts from it (make a new key)"
        ) from None


def eeprom_image(key: KeyFile, vehicle: str, now_unix_s: float) -> tuple[bytes, int]:
    """The EEPROM record for `vehicle` with `key`, and its counter floor."""
    from groundstation.protocol.auth import eeprom_record, radio_key, start_counter

    check_name(vehicle)
    floor = start_counter(created_unix(key), now_unix_s)
    return eeprom_record(radio_key(key.secret, vehicle), floor), floor


def radio_encoder(key: KeyFile, vehicle: str, now_unix_s: float) -> AuthEncoder:
    """What the ground station seals `vehicle`'s uplink with (the shell passes `time.time()`):
    the vehicle's radio key and the counter from the key's age, so it starts above the floor
    written at provisioning and above every frame a previous run sent."""
    from groundstation.protocol.auth import AuthEncoder, radio_key, start_counter
    from groundstation.protocol.codecs import GROUND_SENDS

    check_name(vehicle)
    start = start_counter(created_unix(key), now_unix_s)
    return AuthEncoder(radio_key(key.secret, vehicle), start, GROUND_SENDS)


def intel_hex(data: bytes, address: int = 0) -> str:
    """`data` at `address` as Intel HEX (16-byte data records, then the end record)."""
    lines = []
    for off in range(0, len(data), 16):
        chunk = data[off : off + 16]
        a = address + off
        rec = bytes((len(chunk), (a >> 8) & 0xFF, a & 0xFF, 0)) + chunk
        lines.append(f":{rec.hex().upper()}{(-sum(rec)) & 0xFF:02X}")
    lines.append(":00000001FF")
    return "\n".join(lines) + "\n"


def write_secret_file(path: str | os.PathLike[str], text: str) -> Path:
    """Write `text` to `path` with mode 0600 from its creation (it holds the key)."""
    p = Path(path).expanduser()
    p.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, text.encode("ascii"))
    finally:
        os.close(fd)
    return p
