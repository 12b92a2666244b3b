"""Vectorised first-order recursions used by the DCM planner.

The reverse-time DCM integration (Eq. 6), the forward CoM integration (Eq. 5) and the
backward natural-frequency integration are all sample-to-sample recursions. The two
linear ones are evaluated in closed form with cumulative sums (no Python loop); the
frequency Riccati equation is solved exactly for piecewise-constant coefficients.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

_LOG_SPAN = 600.0  # max |Σ log φ| per block, keeps exp() far from overflow


def linear_recursion(phi: np.ndarray, c: np.ndarray, x0: np.ndarray) -> np.ndarray:
    """Return x (N+1, d) with x_0 = x0 and x_{k+1} = φ_k x_k + c_k, for 0 < φ_k ≤ 1.

    Closed form x_k = e^{L_k}(x_0 + Σ_{j<k} e^{-L_{j+1}} c_j), L_k = Σ_{i<k} log φ_i,
    evaluated in blocks whose |L| stays below 600 so nothing overflows. A constant φ
    (level walking) is filtered directly with :func:`scipy.signal.lfilter`.
    """
    n = phi.shape[0]
    out = np.empty((n + 1, c.shape[1]))
    out[0] = x0
    if n > 0 and phi[0] == phi[-1] and np.all(phi == phi[0]):
        f = float(phi[0])
        out[1:] = lfilter([1.0], [1.0, -f], c, axis=0, zi=f * np.asarray(x0, dtype=float)[None, :])[0]
        return out
    logphi = np.log(phi)
    start = 0
    while start < n:
        cum = np.cumsum(logphi[start:])
        end = start + max(1, int(np.searchsorted(-cum, _LOG_SPAN, side="right")))
        cum = cum[: end - start]
        acc = np.cumsum(np.exp(-cum)[:, None] * c[start:end], axis=0)
        acc += out[start]
        out[start + 1:end + 1] = np.exp(cum)[:, None] * acc
        start = end
    return out


def riccati_backward(beta: np.ndarray, omega_end: float, dt: float) -> np.ndarray:
    """Natural frequency ω at the N+1 nodes from ω̇ = ω² − β, integrated backward in time.

    ``beta`` (N,) holds β = ω² − ω̇ on each interval (taken constant there, e.g. its
    mid-interval value); ``omega_end`` is ω at the last node. With b = √β constant, the
    exact solution is q(t) = q_end e^{-2b(t_end − t)}, q = (ω − b)/(ω + b), which is
    evaluated vectorised on runs of equal β and step by step elsewhere. Backward in time
    the equation is stable (ω → √β).
    """
    n = beta.shape[0]
    omega = np.empty(n + 1)
    omega[n] = omega_end
    b_all = np.sqrt(beta)
    change = np.flatnonzero(beta[1:] != beta[:-1]) + 1          # run starts (interval idx)
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [n]))
    for s, e in zip(starts[::-1], ends[::-1]):
        b = float(b_all[s])
        w_end = float(omega[e])
        if e - s >= 8:
            q_end = (w_end - b) / (w_end + b)
            q = q_end * np.exp(-2.0 * b * dt * np.arange(e - s, 0, -1))
            omega[s:e] = b * (1.0 + q) / (1.0 - q)
        else:
            decay = math.exp(-2.0 * b * dt)
            w = w_end
            for k in range(e - 1, s - 1, -1):
                q = (w - b) / (w + b) * decay
                w = b * (1.0 + q) / (1.0 - q)
                omega[k] = w
    return omega
