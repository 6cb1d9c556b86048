"""`groundstation`: the operator's program from the command line (`main`), and its log commands."""

from groundstation.cli.main import main

__all__ = ["main"]
