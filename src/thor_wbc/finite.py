"""The per-tick finite check of array inputs: one reduction, the details only on failure.

Every core checks its inputs each tick (NaN or inf must be rejected with a reason, never
propagated into motion). ``x · x`` is finite exactly when every entry is finite and none
is beyond ~1e154 (a magnitude no joint angle, rate, force or torque has), and it costs
one BLAS reduction without temporaries, cheaper than ``np.isfinite(x).all()``. Callers raise
their own error type with :func:`why_not_finite` as the reason.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def is_finite(x: NDArray[np.float64]) -> bool:
    """True when every entry of the float array ``x`` is finite and below ~1e154 in magnitude."""
    flat = x if x.ndim == 1 else x.reshape(-1)
    return math.isfinite(flat.dot(flat))   # numpy warns "overflow" for the absurd ones it rejects


def why_not_finite(name: str, x: NDArray[np.float64], labels: Sequence[str] | None = None) -> str:
    """Why ``x`` failed :func:`is_finite`: its NaN/inf entries (by index, or by ``labels``), or overflow."""
    bad = np.flatnonzero(~np.isfinite(np.asarray(x, dtype=float).reshape(-1)))
    if not bad.size:
        return f"entries of {name} too large (overflow)"
    where = [labels[k] for k in bad] if labels is not None else bad.tolist()
    return f"non-finite entries in {name} at {where}"
