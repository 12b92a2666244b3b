"""Small multi-channel discrete filters of the low-level controller (Sec. 5.1).

Every filter holds ``n`` independent channels (one per joint or actuator) and is stepped
once per sample with an ``(n,)`` array. Continuous prototypes are discretised with the
bilinear (Tustin) transform of :func:`scipy.signal.bilinear`, pre-warped at the
characteristic frequency so that notch and break frequencies are exact; the per-sample
difference equations are the direct form II transposed of :func:`biquad_channel`, compiled
with numba (the drives step them 2000 times per simulated second).

- :class:`NotchFilter`: Eq. (23), ``Q_n(s) = (s² + ω_n²) / (s² + ω_n/Q s + ω_n²)``
  (torque setpoints: 20 Hz, Q = 10; SEA motor current: ~300 Hz).
- :class:`LowPass2`: second-order low-pass ``ω²/(s² + 2ζω s + ω²)`` (the DOB Q-filter Q_d).
- :class:`LeakyIntegrator`: Eq. (24), ``q̈*_a = α (q̇ − q̇*_a) + q̈_a``, integrated exactly
  for inputs held over a sample.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray
from scipy import signal


class FilterInputError(ValueError):
    """A filter received a non-finite or mis-shaped input, or a bad design parameter."""


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise FilterInputError(f"{name} must be a positive finite number, got {value!r}")
    return value


def tustin(num: ArrayLike, den: ArrayLike, dt: float, prewarp_hz: float | None = None
           ) -> tuple[NDArray, NDArray]:
    """Discretise the continuous transfer function ``num(s)/den(s)`` (orders ≤ 2).

    Args:
        num, den: polynomial coefficients in descending powers of s.
        dt: sample period (s).
        prewarp_hz: frequency (Hz) at which the discrete response equals the continuous
            one exactly; ``None`` for the plain bilinear transform.

    Returns:
        ``(b, a)`` of length 3 with ``a[0] == 1``.
    """
    dt = _check_positive("dt", dt)
    fs = 1.0 / dt
    if prewarp_hz is not None:
        w = 2.0 * math.pi * _check_positive("prewarp_hz", prewarp_hz)
        if w * dt / 2.0 >= math.pi / 2.0:
            raise FilterInputError(f"prewarp frequency {prewarp_hz} Hz is above Nyquist ({fs / 2} Hz)")
        fs = w / (2.0 * math.tan(w * dt / 2.0))
    b, a = signal.bilinear(np.atleast_1d(num), np.atleast_1d(den), fs=fs)
    # Coefficients are in powers of z^-1: pad lower-order sections at the end.
    b = np.concatenate([b, np.zeros(3 - len(b))])
    a = np.concatenate([a, np.zeros(3 - len(a))])
    return b / a[0], a / a[0]


@njit(cache=True, inline="always")
def biquad_channel(coef: NDArray, z: NDArray, k: int, x: float) -> float:
    """One sample of channel ``k`` in direct form II transposed; returns ``y``.

    ``y = b0 x + z1;  z1 ← b1 x − a1 y + z2;  z2 ← b2 x − a2 y`` with ``coef`` rows
    ``(b0, b1, b2, a1, a2)`` and ``z`` rows ``(z1, z2)``, both ``(·, n)``.
    """
    y = coef[0, k] * x + z[0, k]
    z[0, k] = coef[1, k] * x - coef[3, k] * y + z[1, k]
    z[1, k] = coef[2, k] * x - coef[4, k] * y
    return y


@njit(cache=True)
def _biquad_step(coef: NDArray, z: NDArray, x: NDArray, y: NDArray) -> None:
    for k in range(x.shape[0]):
        y[k] = biquad_channel(coef, z, k, x[k])


class Biquad:
    """``n`` parallel second-order sections, direct form II transposed.

    Args:
        b, a: coefficients ``(3,)`` shared by all channels, or ``(n, 3)`` per channel
            (``a[..., 0]`` must be 1).
        n: number of channels.

    Attributes:
        coef: ``(5, n)`` rows ``b0, b1, b2, a1, a2`` (also as the views ``b0`` … ``a2``).
        z: ``(2, n)`` state rows ``z1, z2``.
    """

    def __init__(self, b: ArrayLike, a: ArrayLike, n: int) -> None:
        b = np.broadcast_to(np.asarray(b, dtype=float), (n, 3))
        a = np.broadcast_to(np.asarray(a, dtype=float), (n, 3))
        if not np.allclose(a[:, 0], 1.0):
            raise FilterInputError("denominator must be normalised (a[0] == 1)")
        self.n = int(n)
        self.coef = np.vstack([b.T, a[:, 1:].T])
        self.b0, self.b1, self.b2, self.a1, self.a2 = self.coef
        self.z = np.zeros((2, n))
        self._y = np.zeros(n)

    @property
    def dc_gain(self) -> NDArray:
        """Gain at z = 1 per channel."""
        return (self.b0 + self.b1 + self.b2) / (1.0 + self.a1 + self.a2)

    def reset(self, x0: ArrayLike | float = 0.0, mask: NDArray | None = None) -> None:
        """Set the state to the steady state reached for a constant input ``x0``.

        Args:
            x0: constant input, scalar or (n,).
            mask: (n,) bool; only these channels are reset (all if ``None``).
        """
        x = np.broadcast_to(np.asarray(x0, dtype=float), (self.n,))
        y = self.dc_gain * x
        z2 = self.b2 * x - self.a2 * y
        z1 = self.b1 * x - self.a1 * y + z2
        sel = slice(None) if mask is None else mask
        self.z[1, sel], self.z[0, sel], self._y[sel] = z2[sel], z1[sel], y[sel]

    def step(self, x: NDArray) -> NDArray:
        """Filter one sample ``x`` (n,) and return the output (a view reused next call)."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.n,):
            raise FilterInputError(f"expected a ({self.n},) sample, got shape {x.shape}")
        _biquad_step(self.coef, self.z, x, self._y)
        return self._y


class NotchFilter(Biquad):
    """Second-order notch of Eq. (23), ``Q_n(s) = (s² + ω_n²)/(s² + (ω_n/Q) s + ω_n²)``.

    Args:
        f_hz: notch frequency ``ω_n / 2π`` (Hz).
        Q: quality factor (dimensionless; bandwidth ``f_hz / Q``).
        dt: sample period (s).
        n: number of channels.
    """

    def __init__(self, f_hz: float, Q: float, dt: float, n: int) -> None:
        w = 2.0 * math.pi * _check_positive("f_hz", f_hz)
        q = _check_positive("Q", Q)
        b, a = tustin([1.0, 0.0, w * w], [1.0, w / q, w * w], dt, prewarp_hz=f_hz)
        super().__init__(b, a, n)
        self.f_hz, self.Q = float(f_hz), q

    def __repr__(self) -> str:
        return f"NotchFilter(f_hz={self.f_hz}, Q={self.Q}, n={self.n})"


class LowPass2(Biquad):
    """Second-order low-pass ``ω²/(s² + 2ζω s + ω²)`` (unity DC gain).

    Args:
        f_hz: break frequency ``ω / 2π`` (Hz); zeta: damping ratio; dt: sample period (s).
    """

    def __init__(self, f_hz: float, zeta: float, dt: float, n: int) -> None:
        w = 2.0 * math.pi * _check_positive("f_hz", f_hz)
        z = _check_positive("zeta", zeta)
        b, a = tustin([w * w], [1.0, 2.0 * z * w, w * w], dt, prewarp_hz=f_hz)
        super().__init__(b, a, n)


class LeakyIntegrator:
    """Velocity-setpoint integrator of Eq. (24): ``q̈*_a = α (q̇ − q̇*_a) + q̈_a``.

    ``q̇*_a`` integrates the optimised acceleration ``q̈_a`` and leaks towards the
    estimated velocity ``q̇`` at rate ``α`` (1/s; paper: 75 lower body, 0 upper body).
    The ODE is solved exactly for ``q̇`` and ``q̈_a`` held over one sample:
    ``q̇*⁺ = q̇ + e^{−αΔt}(q̇* − q̇) + q̈_a (1 − e^{−αΔt})/α`` (``q̇* + q̈_a Δt`` for α = 0).

    Args:
        alpha: leak rate(s) α ≥ 0, scalar or ``(n,)`` (1/s).
        dt: sample period (s).
        n: number of joints.
    """

    def __init__(self, alpha: ArrayLike | float, dt: float, n: int) -> None:
        dt = _check_positive("dt", dt)
        alpha = np.broadcast_to(np.asarray(alpha, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(alpha)) or np.any(alpha < 0.0):
            raise FilterInputError(f"alpha must be finite and >= 0, got {alpha}")
        self.n, self.dt, self.alpha = int(n), dt, alpha
        self._decay = np.exp(-alpha * dt)
        with np.errstate(divide="ignore", invalid="ignore"):
            self._gain = np.where(alpha > 0.0, (1.0 - self._decay) / np.where(alpha > 0, alpha, 1.0), dt)
        self.qd_star = np.zeros(n)

    def reset(self, qd0: ArrayLike | float = 0.0) -> None:
        """Set the integrated velocity setpoint ``q̇*_a`` (rad/s)."""
        self.qd_star[:] = np.broadcast_to(np.asarray(qd0, dtype=float), (self.n,))

    def step(self, qdd_a: NDArray, qd: NDArray) -> NDArray:
        """Advance one sample.

        Args:
            qdd_a: optimised joint accelerations ``q̈_a`` (n,) (rad/s²).
            qd: estimated joint velocities ``q̇`` (n,) (rad/s).

        Returns:
            The velocity setpoint ``q̇*_a`` (n,) (rad/s), an internal array.

        Raises:
            FilterInputError: an input is not finite or has the wrong shape.
        """
        if qdd_a.shape != (self.n,) or qd.shape != (self.n,):
            raise FilterInputError(f"expected ({self.n},) inputs, got {qdd_a.shape} and {qd.shape}")
        if not (np.all(np.isfinite(qdd_a)) and np.all(np.isfinite(qd))):
            raise FilterInputError("non-finite acceleration or velocity input")
        s = self.qd_star
        s -= qd
        s *= self._decay
        s += qd
        s += self._gain * qdd_a
        return s
