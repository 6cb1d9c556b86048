"""Shared by every test module.

- ``firmware/host`` goes on ``sys.path`` here and only here: ``qlcore`` (ctypes bindings of the
  C firmware core) and ``fwdiff`` (the differential harness) live there, not in the installed
  packages.
- Every test folder is a package (``__init__.py``), so pytest puts the repository root on
  ``sys.path`` and shared helpers are imported as ``from tests.support.X import ...``; no test
  module imports another.
- Markers (registered in pyproject.toml, ``--strict-markers``): ``slow`` for tests that take
  seconds each (real-time flights, subprocesses, volume runs), ``e2e`` for the end-to-end ones
  in tests/system/ (both programs, real ptys, subprocesses, tmux). ``make test-fast`` runs
  ``-m "not slow"``.
"""

from __future__ import annotations

import sys

from tests.support.paths import FIRMWARE_HOST

if str(FIRMWARE_HOST) not in sys.path:
    sys.path.insert(0, str(FIRMWARE_HOST))
