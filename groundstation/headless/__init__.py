"""Flight scripts (`groundstation --headless SCRIPT`): the format, its pure runner, the run.

`parse_script`/`load_script` read a script (`ScriptError` says the line and what is expected),
`ScriptRunner` turns snapshots into operator requests and emulator actions (pure), and
`run_script` flies it against the live runtime with no UI.
"""

from groundstation.headless.errors import ScriptError
from groundstation.headless.run import run_script, summary_lines
from groundstation.headless.runner import EmulatorAction, ScriptRunner
from groundstation.headless.script import load_script, parse_script

__all__ = [
    "EmulatorAction",
    "ScriptError",
    "ScriptRunner",
    "load_script",
    "parse_script",
    "run_script",
    "summary_lines",
]
