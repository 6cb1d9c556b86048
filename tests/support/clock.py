"""A clock the test sets by hand: `clock.t = ...`; calling it returns `t`."""

from __future__ import annotations


class FakeClock:
    def __init__(self, t: float = 0.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t
