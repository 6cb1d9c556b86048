"""Where things are in the checkout, independent of how deep a test module sits."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # the repository
FIRMWARE = ROOT / "firmware"
FIRMWARE_HOST = FIRMWARE / "host"  # qlcore, fwdiff (put on sys.path by tests/conftest.py)
FLIGHTS = ROOT / "flights"
