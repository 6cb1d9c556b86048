"""Helpers shared by several test modules (`from tests.support.X import ...`); no tests here."""
