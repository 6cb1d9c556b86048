"""`python -m groundstation`: the `groundstation` program (`groundstation.cli.main`)."""

from groundstation.cli.main import main

if __name__ == "__main__":
    raise SystemExit(main())
