"""The PD law's numeric guard (two ufuncs, for speed) clips exactly as ``np.clip`` does."""

from __future__ import annotations

import numpy as np

from groundstation.control.pd import NUMERIC_GUARD, _guard


def test_guard_is_np_clip_to_the_bit() -> None:
    rng = np.random.default_rng(7)
    cases = [rng.normal(0.0, 2.0 * NUMERIC_GUARD, 3) for _ in range(5000)]
    cases += [
        np.array([np.inf, -np.inf, -0.0]),
        np.array([0.0, NUMERIC_GUARD, -NUMERIC_GUARD]),
        np.array([np.nan, 1e300, -1e300]),
        np.array([5e-324, -5e-324, 1.0]),
    ]
    clipped = 0
    for x in cases:
        want = np.clip(x, -NUMERIC_GUARD, NUMERIC_GUARD)
        assert _guard(x).tobytes() == want.tobytes(), x
        clipped += int((want != x).any())
    assert clipped > 1000  # the bounds were hit, not only passed through
