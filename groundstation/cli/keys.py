"""`groundstation keys`: make and inspect the key files (groundstation.keys).

    groundstation keys new NAME [--dir DIR] [--force] [--passphrase-stdin]
    groundstation keys show NAME|FILE [--dir DIR] [--passphrase]
    groundstation keys provision NAME [--key FILE] [--dir DIR] [--eep OUT] [--port DEVICE]

`new` writes DIR/NAME.key (0600; DIR default ~/.config/quadlink/keys, made 0700) and prints the
provisioning steps: the radio's and MAVLink's (the bridge's `--mavlink-key`, and the same key
in MAVProxy from the passphrase). `provision` writes vehicle NAME's radio key record as an
EEPROM image (`--eep`, mode 0600; `make -C firmware eeprom KEY=… VEHICLE=…` calls it) and prints
the avrdude command that flashes it over USB (groundstation.keys.provision says why at flash
time); without `--eep` it prints the make and avrdude commands.
The passphrase is printed by `new` and by `show --passphrase` only: to this terminal, never to a
log.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

MAVPROXY_HINT = """\
MAVLink signing (the bridge then refuses unsigned, forged and replayed messages):
  groundstation --mavlink udpout:127.0.0.1:14550 --mavlink-key {path} …
  MAVProxy (--master=udpin:127.0.0.1:14550) derives the same key from the passphrase:
    signing key {phrase}
  or, before starting MAVProxy (with its signing module: --default-modules=…,signing), add
  the line "udpin:127.0.0.1:14550 {phrase}" (its --master, the passphrase)
  to ~/.mavproxy/signing.keys. `signing setup PASSPHRASE` works too, but it also sends the
  key over the link in clear (to program a vehicle); the bridge refuses that message and
  keeps its key file's."""

RADIO_HINT = """\
Radio (authenticated v2 frames, firmware/PROTOCOL.md): write {name}'s radio key into the
vehicle's EEPROM over USB, at flash time:
  groundstation keys provision {name} --dir {dir}
(it prints the make and avrdude commands). The vehicle then takes authenticated frames only."""


def _cmd_new(args: argparse.Namespace) -> int:
    from groundstation.keys import new_key
    from groundstation.keys.store import key_path

    phrase = None
    if args.passphrase_stdin:
        phrase = sys.stdin.readline().strip()
    path, key = new_key(args.name, args.dir, passphrase=phrase, force=args.force)
    directory = path.parent
    print(f"key {key.name}: {path} (mode 0600, fingerprint {key.secret.fingerprint})")
    print()
    print(RADIO_HINT.format(name=key.name, dir=directory))
    print()
    assert key_path(key.name, directory) == path
    print(MAVPROXY_HINT.format(path=path, phrase=key.passphrase))
    print()
    print("The passphrase is the key: keep it off screens, chats and logs. "
          f"`groundstation keys show {path} --passphrase` prints it again.")  # fmt: skip
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from groundstation.keys import load_key
    from groundstation.keys.store import key_path

    path = key_path(args.key, args.dir)
    key = load_key(path)
    print(f"key {key.name}: {path}")
    print(f"  fingerprint {key.secret.fingerprint}, created {key.created}")
    if key.passphrase is None:
        print("  no passphrase (a raw key): MAVProxy cannot derive it; give it the key another way")
    elif args.passphrase:
        print(f"  passphrase {key.passphrase}   (MAVProxy: signing key {key.passphrase})")
    else:
        print("  passphrase: give --passphrase to print it (for MAVProxy's `signing key`)")
    return 0


def _cmd_provision(args: argparse.Namespace) -> int:
    import time

    from groundstation.keys import load_key
    from groundstation.keys.provision import AVRDUDE, eeprom_image, intel_hex, write_secret_file
    from groundstation.keys.store import key_path

    path = key_path(args.key or args.name, args.dir)
    key = load_key(path)
    if args.eep is None:
        eep = f"firmware/build/avr/{args.name}.eep"
        print(f"vehicle {args.name}: radio key from {path} (fingerprint {key.secret.fingerprint})")
        print("1. make the EEPROM image (mode 0600; it holds the key):")
        print(f"     make -C firmware eeprom KEY={path} VEHICLE={args.name}")
        print("2. flash it over USB (the board in hand; the flight HEX is flashed without it):")
        print("     " + AVRDUDE.format(port=args.port, eep=eep))
        print(f"3. delete {eep}; reboot the vehicle. It now takes authenticated frames only.")
        return 0
    record, floor = eeprom_image(key, args.name, time.time())
    out = write_secret_file(args.eep, intel_hex(record))
    print(f"vehicle {args.name}: EEPROM image {out} (mode 0600, {len(record)} bytes, counter "
          f"floor {floor}, key fingerprint {key.secret.fingerprint})")  # fmt: skip
    print("flash it over USB, then delete it:")
    print("  " + AVRDUDE.format(port=args.port, eep=out))
    return 0


def register(sub: Any) -> None:
    """Add `keys new|show|provision` to the top-level subparsers `sub`."""
    keys = sub.add_parser(
        "keys",
        help="make and inspect key files (radio keys, MAVLink signing)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ks = keys.add_subparsers(dest="keys_command", required=True)
    dir_help = "key directory (default $XDG_CONFIG_HOME/quadlink/keys or ~/.config/quadlink/keys)"
    new = ks.add_parser("new", help="make NAME's key file (0600) and print how to provision it")
    new.add_argument("name", metavar="NAME", help="a vehicle (quad1 …) or e.g. mavlink")
    new.add_argument("--dir", default=None, help=dir_help)
    new.add_argument("--force", action="store_true", help="replace an existing key file")
    new.add_argument(
        "--passphrase-stdin",
        action="store_true",
        help="read the passphrase from stdin (e.g. one MAVProxy uses already) instead of "
        "making one",
    )
    new.set_defaults(func=_cmd_new)
    show = ks.add_parser("show", help="a key file's fingerprint (and passphrase, if asked)")
    show.add_argument("key", metavar="NAME|FILE")
    show.add_argument("--dir", default=None, help=dir_help)
    show.add_argument("--passphrase", action="store_true", help="print the passphrase too")
    show.set_defaults(func=_cmd_show)
    prov = ks.add_parser("provision", help="vehicle NAME's radio key as an EEPROM image, and "
                         "the avrdude command that flashes it")  # fmt: skip
    prov.add_argument("name", metavar="NAME", help="the vehicle (its name enters the radio key)")
    prov.add_argument("--key", default=None, metavar="FILE|NAME",
                      help="key file (default: NAME's)")  # fmt: skip
    prov.add_argument("--eep", default=None, metavar="OUT",
                      help="write the EEPROM image (Intel HEX, 0600) here")  # fmt: skip
    prov.add_argument("--port", default="/dev/ttyACM0", metavar="DEVICE",
                      help="the board's USB port, for the printed avrdude command")  # fmt: skip
    prov.add_argument("--dir", default=None, help=dir_help)
    prov.set_defaults(func=_cmd_provision)
