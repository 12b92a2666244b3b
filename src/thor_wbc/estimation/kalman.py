"""Steady-state SISO kinematic Kalman filters for velocities: Eqs. (29)-(30).

Each velocity channel (a component of the generalized velocity q̇) is filtered by

    v_k^- = A v_{k-1}^+ + B u_k,
    v_k^+ = v_k^- + K (y_k - (C v_k^- + D u_k)),                 Eq. (29)

with A = 1, B = ΔT, C = 1, D = ΔT/2 (a Tustin discretisation of v̇ = u), ``u_k`` the admissible
acceleration q̈_a from the whole-body QP and ``y_k`` the velocity measurement. The gain is the
steady-state Kalman gain

    K = P C^T (C P C^T + R)^-1 = P (P + R)^-1,                   Eq. (30)

with P the steady-state *a priori* error covariance, the solution of the discrete algebraic
Riccati equation P = A P A^T - A P C^T (C P C^T + R)^-1 C P A^T + Q (for A = C = 1:
P² = Q (P + R)), Q the process-noise and R the measurement-noise variance of the channel.

In the Tustin realisation the *output* ``C v + D u`` is the velocity at the sample instant
(the state ``v`` lags it by ΔT/2 under a constant acceleration), so :meth:`KinematicKalmanBank.step`
returns the filtered output ŷ_k = v_k^+ + D u_k; with u = 0 the two coincide.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_discrete_are

from thor_wbc.estimation.errors import EstimatorConfigError

Vector = NDArray[np.float64]


def steady_state_prior_covariance(process_noise: float, measurement_noise: float) -> float:
    """Steady-state a priori covariance P of the scalar filter (A = C = 1), Eq. (30).

    Solves the discrete algebraic Riccati equation with scipy (dual of the control DARE).

    Args:
        process_noise: Q > 0, variance of the per-step velocity change not explained by u [(unit/s)²].
        measurement_noise: R > 0, variance of the velocity measurement [(unit/s)²].

    Raises:
        EstimatorConfigError: Q or R not finite and > 0.
    """
    for name, value in (("process_noise", process_noise), ("measurement_noise", measurement_noise)):
        if not (np.isfinite(value) and value > 0.0):
            raise EstimatorConfigError(f"Kalman {name} must be finite and > 0, got {value}")
    one = np.ones((1, 1))
    return float(solve_discrete_are(one, one, np.array([[process_noise]]), np.array([[measurement_noise]]))[0, 0])


def steady_state_gain(process_noise: float, measurement_noise: float) -> float:
    """Steady-state Kalman gain K = P (P + R)^-1 of Eq. (30)."""
    p = steady_state_prior_covariance(process_noise, measurement_noise)
    return p / (p + measurement_noise)


class KinematicKalmanBank:
    """A bank of independent steady-state velocity filters, Eq. (29), one per channel.

    Args:
        dt: ΔT, the sample period [s].
        process_noise: (n,) Q per channel.
        measurement_noise: (n,) R per channel.

    Attributes:
        dt, n: period and channel count.
        P, K: (n,) steady-state a priori covariance and gain (Eq. 30).
        state: (n,) a posteriori state v_k^+.
        output: (n,) filtered velocity ŷ_k = v_k^+ + D u_k (overwritten by every step).
    """

    def __init__(self, dt: float, process_noise: ArrayLike, measurement_noise: ArrayLike) -> None:
        if not (np.isfinite(dt) and dt > 0.0):
            raise EstimatorConfigError(f"Kalman filter period dt must be > 0, got {dt}")
        q = np.asarray(process_noise, dtype=np.float64).ravel()
        r = np.asarray(measurement_noise, dtype=np.float64).ravel()
        if q.shape != r.shape:
            raise EstimatorConfigError(f"process/measurement noise shapes differ: {q.shape} vs {r.shape}")
        self.dt = float(dt)
        self.n = q.size
        cache: dict[tuple[float, float], float] = {}
        self.P = np.empty(self.n)
        for i, key in enumerate(zip(q.tolist(), r.tolist())):
            if key not in cache:
                cache[key] = steady_state_prior_covariance(*key)
            self.P[i] = cache[key]
        self.K = self.P / (self.P + r)
        self.state = np.zeros(self.n)
        self.output = np.zeros(self.n)
        self._innovation = np.zeros(self.n)

    def reset(self, y: ArrayLike, u: ArrayLike | None = None, channels: slice = slice(None)) -> Vector:
        """Start from the measurement: v^+ = y - D u, so the output equals y (no start transient)."""
        v = self.state[channels]
        np.copyto(v, y)
        if u is not None:
            v -= 0.5 * self.dt * np.asarray(u)
        np.copyto(self.output[channels], y)
        return self.output[channels]

    def step(self, u: Vector, y: Vector | None, channels: slice = slice(None)) -> Vector:
        """One prediction and correction of Eq. (29) for ``channels``; returns the output view.

        Args:
            u: accelerations u_k for these channels (zeros when the QP has not answered yet).
            y: velocity measurements y_k, or None for prediction only (no measurement this tick).
        """
        v = self.state[channels]
        out = self.output[channels]
        v += self.dt * u                                  # v_k^- = v_{k-1}^+ + ΔT u_k
        np.multiply(u, 0.5 * self.dt, out=out)            # D u_k
        if y is not None:
            e = self._innovation[channels]
            np.subtract(y, v, out=e)
            e -= out                                      # y_k - (C v_k^- + D u_k)
            e *= self.K[channels]
            v += e                                        # v_k^+
        out += v                                          # ŷ_k = C v_k^+ + D u_k
        return out

    def __repr__(self) -> str:
        return f"KinematicKalmanBank(n={self.n}, dt={self.dt:g}, K in [{self.K.min():.3g}, {self.K.max():.3g}])"
