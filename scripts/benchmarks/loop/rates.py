"""The control rates ``bench.py loop`` may run at, and the search for the highest that keeps up.

sim_bridge needs a control period of a whole number of physics steps, so a rate is snapped to
one of those (:func:`physics_rate`) or refused; ``--sustained`` bisects over them
(:func:`physics_rates`, :func:`highest_sustained`).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence

SUSTAINED_MIN_HZ = 100.0
"""``--sustained`` searches the control rates from the params' rate down to this one."""
RATE_SNAP = 0.01
"""``--rates`` within this fraction of a rate the physics step allows means that rate (333.3 → 2000/6)."""


def physics_step() -> float:
    """sim_bridge's physics time step [s] (the MuJoCo model's ``opt.timestep``)."""
    from sim_bridge.model import ModelOptions, build_model
    return float(build_model(ModelOptions()).model.opt.timestep)


def physics_rates(timestep: float, high_hz: float, low_hz: float) -> list[float]:
    """The control rates [Hz] a physics step of ``timestep`` [s] allows, from ``high_hz`` down to ``low_hz``.

    sim_bridge needs a control period of a whole number k of physics steps: the rates are
    1 / (k ``timestep``), highest first (2 kHz physics: 500, 400, 333.3, 285.7, 250, ... Hz).
    """
    k_first = max(1, math.ceil(1.0 / (high_hz * timestep) - 1e-9))
    k_last = math.floor(1.0 / (low_hz * timestep) + 1e-9)
    return [1.0 / (k * timestep) for k in range(k_first, k_last + 1)]


def physics_rate(rate_hz: float, timestep: float) -> float:
    """The rate :func:`physics_rates` allows nearest to ``rate_hz``, if within :data:`RATE_SNAP` of it.

    Raises:
        ValueError: no such rate near ``rate_hz`` (the message names the nearest ones).
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"control rate {rate_hz:g} Hz: must be a positive number")
    k = max(1, round(1.0 / (rate_hz * timestep)))
    exact = 1.0 / (k * timestep)
    if abs(exact - rate_hz) > RATE_SNAP * rate_hz:
        near = sorted({1.0 / (j * timestep) for j in (k - 1, k, k + 1) if j >= 1}, reverse=True)
        raise ValueError(f"control rate {rate_hz:g} Hz is not a whole number of {timestep * 1e3:g} ms physics "
                         f"steps; rates near it: {', '.join(f'{hz:g}' for hz in near)} Hz")
    return exact


def highest_sustained(rates: Sequence[float], sustained: Callable[[float], bool]) -> float | None:
    """The highest of ``rates`` (highest first) at which ``sustained(rate)`` holds; None if at none.

    The highest rate is tried first (the goal; one run when it keeps up), then the rest by
    bisection, taking a rate that keeps up to mean that every lower one does too: ~log2 of the
    number of rates runs, each one ``sustained`` call.
    """
    if not rates:
        return None
    if sustained(rates[0]):
        return rates[0]
    lo, hi = 1, len(rates)            # rates[:lo] fail; rates[hi:] keep up (assumed, or measured)
    while lo < hi:
        mid = (lo + hi) // 2
        if sustained(rates[mid]):
            hi = mid
        else:
            lo = mid + 1
    return rates[lo] if lo < len(rates) else None
