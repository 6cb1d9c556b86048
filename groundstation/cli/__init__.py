"""`groundstation`: the operator's program from the command line, and its log commands.

The console script and `python -m groundstation` run `groundstation.cli.main.main`; `logs`
holds the log subcommands (`log info`, `log recover`, `plot`, `replay`), `pipes` the quiet end
of output into a closed pipe, `choices` the names the parser offers (no heavy import).
"""

from groundstation.cli.errors import UsageError

__all__ = ["UsageError"]
