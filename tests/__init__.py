"""quadlink's tests, one folder per package of the source tree (see tests/conftest.py)."""
