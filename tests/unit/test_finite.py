"""The shared per-tick finite check (thor_wbc.finite)."""
from __future__ import annotations

import numpy as np
import pytest

from thor_wbc.finite import is_finite, why_not_finite


def test_finite_arrays_pass_and_bad_entries_are_named():
    x = np.linspace(-3.0, 3.0, 30)
    assert is_finite(x) and is_finite(x.reshape(5, 6)) and is_finite(np.zeros(0))
    for bad in (np.nan, np.inf, -np.inf):
        y = x.copy()
        y[[4, 17]] = bad
        assert not is_finite(y) and not is_finite(y.reshape(5, 6))
        assert why_not_finite("q", y) == "non-finite entries in q at [4, 17]"
    y = x[:3].copy()
    y[1] = np.nan
    assert why_not_finite("tau", y, ("hip", "knee", "ankle")) == "non-finite entries in tau at ['knee']"
    assert not is_finite(np.array([np.inf, -np.inf]))   # cancelling infinities still fail


def test_absurd_magnitudes_are_refused_as_overflow():
    y = np.ones(4)
    y[2] = 1e200
    with pytest.warns(RuntimeWarning, match="overflow"):
        assert not is_finite(y)
    assert why_not_finite("v", y) == "entries of v too large (overflow)"
    y[2] = 1e150   # large but still representable when squared
    assert is_finite(y)
