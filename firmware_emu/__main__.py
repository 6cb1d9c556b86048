"""`python -m firmware_emu`: the `firmware-emu` program (`firmware_emu.cli.main`)."""

from firmware_emu.cli.main import main

if __name__ == "__main__":
    raise SystemExit(main())
