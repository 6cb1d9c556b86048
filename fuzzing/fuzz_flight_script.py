"""atheris target: the flight-script parser (groundstation/headless/script.py).

Input: the bytes of a script file. `load_script` reads them as a file, as
`groundstation --headless FILE` does, and `parse_script` parses the text; the parsed script's
accessors (`vehicles`, `uses_emulator`, each step's `timeout_s`) run too. Anything raised
but `ScriptError` (the package's documented error) is a finding.

    .venv/bin/python fuzzing/fuzz_flight_script.py [libFuzzer flags] [corpus dirs]
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile

import atheris

with atheris.instrument_imports():
    from groundstation.headless.errors import ScriptError
    from groundstation.headless.script import load_script, parse_script

_TMP = os.path.join(tempfile.mkdtemp(prefix="ql-fuzz-script-"), "script.txt")


def check(data: bytes) -> None:
    with open(_TMP, "wb") as f:
        f.write(data)
    try:
        script = load_script(_TMP)
    except ScriptError:
        script = None
    if script is not None:
        script.vehicles()
        script.uses_emulator()
        for step in script.steps:
            assert isinstance(step.timeout_s, float)
    text = data.decode("utf-8", errors="replace")
    with contextlib.suppress(ScriptError):
        parse_script(text)


def main() -> None:
    atheris.Setup(sys.argv, check)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
