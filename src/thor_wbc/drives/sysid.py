"""System identification of the SEA plant on a fixed-end fixture (Sec. 5.1.2).

As in the paper: excite the actuator with a predefined current signal while both ends are
fixed (``ℓ = 0``), compute the frequency response with the H1 estimator
``H(jω) = S_yu(jω) / S_uu(jω)`` (Welch cross/auto spectra, :func:`scipy.signal.csd`), and
fit the second-order model of Eq. (25), ``γ k_S / (m_L s² + b_L s + k_S)``. Only three
combinations are identifiable from force/current data (DC gain γ, ``ω_n² = k_S/m_L``,
``2ζω_n = b_L/m_L``); the spring stiffness is taken from its calibration (Table 1) to
split them into ``m_L`` and ``b_L``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, signal

from thor_wbc.drives.force_control import NominalPlant
from thor_wbc.drives.sea import SeaPlant, SeaSpec


@dataclass(frozen=True)
class FrequencyResponse:
    """H1 estimate: frequencies (Hz), complex response (N/A), coherence."""

    freq_hz: NDArray
    response: NDArray
    coherence: NDArray


def excitation(duration: float, dt: float, rms_current: float, bias_current: float,
               band_hz: tuple[float, float], seed: int = 1) -> NDArray:
    """Band-limited Gaussian noise current (A) around a bias (the "predefined signal").

    The bias preloads the spring so the screw keeps moving one way on average; the noise
    band (Hz) is shaped with a 4th-order Butterworth band-pass.
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration / dt))
    sos = signal.butter(4, band_hz, btype="bandpass", fs=1.0 / dt, output="sos")
    noise = signal.sosfilt(sos, rng.normal(size=n))
    return bias_current + noise * (rms_current / np.std(noise))


def fixed_end_experiment(spec: SeaSpec, current: NDArray, dt: float, seed: int = 0) -> NDArray:
    """Drive one simulated SEA with both ends fixed; return the measured force (N)."""
    plant = SeaPlant(spec, 1, seed=seed)
    plant.reset(0.0)
    zero = np.zeros(1)
    force = np.empty(len(current))
    buf = np.empty(1)
    for k, i in enumerate(current):
        force[k] = plant.measured_force()[0]
        buf[0] = i
        plant.step(buf, zero, zero, dt)
    return force


def h1_estimate(u: NDArray, y: NDArray, dt: float, nperseg: int = 2048) -> FrequencyResponse:
    """H1 frequency response ``S_yu / S_uu`` and coherence of input ``u``, output ``y``."""
    fs = 1.0 / dt
    f, s_uy = signal.csd(u, y, fs=fs, nperseg=nperseg, detrend="constant")
    _, s_uu = signal.welch(u, fs=fs, nperseg=nperseg, detrend="constant")
    _, coh = signal.coherence(u, y, fs=fs, nperseg=nperseg, detrend="constant")
    # scipy's csd(x, y) = E[conj(X) Y] = S_yu in the H1 convention.
    return FrequencyResponse(f, s_uy / s_uu, coh)


def fit_second_order(fr: FrequencyResponse, stiffness: float, band_hz: tuple[float, float],
                     min_coherence: float = 0.8) -> NominalPlant:
    """Fit Eq. (25) to an H1 estimate (relative complex error, coherence-weighted).

    Args:
        fr: frequency response. stiffness: calibrated k_S (N/m).
        band_hz: frequency range used for the fit. min_coherence: points below are dropped.

    Raises:
        ValueError: fewer than 5 usable points in the band.
    """
    sel = (fr.freq_hz >= band_hz[0]) & (fr.freq_hz <= band_hz[1]) & (fr.coherence >= min_coherence)
    if np.count_nonzero(sel) < 5:
        raise ValueError(f"only {np.count_nonzero(sel)} coherent points in {band_hz} Hz")
    w = 2.0 * math.pi * fr.freq_hz[sel]
    h = fr.response[sel]
    weight = np.sqrt(fr.coherence[sel])
    s = 1j * w

    def model(x: NDArray) -> NDArray:
        gamma, wn, zeta = x
        return gamma * wn * wn / (s * s + 2.0 * zeta * wn * s + wn * wn)

    def residual(x: NDArray) -> NDArray:
        r = weight * (model(x) / h - 1.0)
        return np.concatenate([r.real, r.imag])

    x0 = np.array([abs(h[0]), w[np.argmax(np.abs(h))], 0.2])
    sol = optimize.least_squares(residual, x0, bounds=([0.0, 1.0, 1e-4], [np.inf, np.inf, 10.0]))
    gamma, wn, zeta = sol.x
    mass = stiffness / wn ** 2
    return NominalPlant(dc_gain=float(gamma), stiffness=float(stiffness), mass=float(mass),
                        damping=float(2.0 * zeta * wn * mass))


def identify(spec: SeaSpec, dt: float, duration: float, rms_current: float,
             bias_current: float, band_hz: tuple[float, float], seed: int = 1
             ) -> tuple[NominalPlant, FrequencyResponse]:
    """Run the whole fixed-fixture identification on a simulated SEA."""
    u = excitation(duration, dt, rms_current, bias_current, band_hz, seed)
    y = fixed_end_experiment(spec, u, dt, seed=seed)
    fr = h1_estimate(u, y, dt)
    return fit_second_order(fr, spec.spring_stiffness, band_hz), fr
