"""Time-varying divergent component of motion (DCM): Eqs. (4)-(9), (19), (20).

Notation (paper Sec. 2.3, all vectors 3D in the world frame, z up):

* ``x`` CoM position [m], ``xd`` CoM velocity [m/s];
* ``xi`` (ξ) DCM [m], ``omega`` (ω) its time-varying natural frequency [1/s] and
  ``omega_dot`` (ω̇) [1/s²];
* ``r_vrp`` virtual repellent point, ``r_ecmp`` enhanced centroidal moment pivot [m];
* ``l_dot`` (l̇) linear momentum rate of change [N], ``m`` total mass [kg],
  ``g`` gravity magnitude [m/s²] (gravity vector ``[0, 0, g]`` as in the paper).

The time-varying DCM dynamics require ω > 0 and ω² − ω̇ > 0 (Sec. 4.1); every function
here checks them and raises :class:`DCMFrequencyError` otherwise.

Note on Eq. (19): the paper prints the DCM control law with ``1/(ω − ω̇)``. Solving the
DCM dynamics Eq. (6), ξ̇ = (ω − ω̇/ω)(ξ − r_vrp), for the VRP that produces a desired
ξ̇_d gives r_vrp = ξ − ξ̇_d/(ω − ω̇/ω). Only this form yields, with ideal VRP tracking,
the error dynamics ė = −k_ξ e − k_Ξ ∫e (e = ξ_r − ξ); :class:`DCMTracker` implements it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from thor_wbc.finite import is_finite
from thor_wbc.params import doc

GRAVITY = 9.81
"""Default gravity magnitude g [m/s²] (planners take theirs from params)."""


class DCMFrequencyError(ValueError):
    """ω ≤ 0 or ω² − ω̇ ≤ 0 (or not finite): the DCM dynamics Eq. (6) are not controllable."""


class DCMInputError(ValueError):
    """A DCM quantity (position, velocity, gain, mass) is not finite or out of range."""


def check_frequency(omega: float, omega_dot: float) -> float:
    """Validate ω and ω̇ and return ω² − ω̇ (> 0).

    Raises:
        DCMFrequencyError: ω or ω̇ not finite, ω ≤ 0 or ω² − ω̇ ≤ 0.
    """
    if not (np.isfinite(omega) and np.isfinite(omega_dot)):
        raise DCMFrequencyError(f"DCM frequency not finite: omega={omega}, omega_dot={omega_dot}")
    if omega <= 0.0:
        raise DCMFrequencyError(f"DCM natural frequency must be > 0, got omega={omega:.6g} 1/s")
    beta = omega * omega - omega_dot
    if beta <= 0.0:
        raise DCMFrequencyError(
            f"omega^2 - omega_dot must be > 0, got {beta:.6g} (omega={omega:.6g}, "
            f"omega_dot={omega_dot:.6g}); the CoM would need z_ddot <= -g or z <= z_ecmp")
    return beta


def _vec3(name: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise DCMInputError(f"{name} must have shape (3,), got {arr.shape}")
    if not is_finite(arr):
        raise DCMInputError(f"{name} is not finite: {arr}")
    return arr


def dcm_from_com(x: Any, xd: Any, omega: float) -> np.ndarray:
    """Eq. (4): ξ = x + ẋ/ω."""
    check_frequency(omega, 0.0)
    return _vec3("x", x) + _vec3("xd", xd) / omega


def com_velocity(xi: Any, x: Any, omega: float) -> np.ndarray:
    """Eq. (5): ẋ = ω(ξ − x), the stable first-order CoM dynamics."""
    check_frequency(omega, 0.0)
    return omega * (_vec3("xi", xi) - _vec3("x", x))


def dcm_velocity(xi: Any, r_vrp: Any, omega: float, omega_dot: float) -> np.ndarray:
    """Eq. (6): ξ̇ = (ω − ω̇/ω)(ξ − r_vrp)."""
    beta = check_frequency(omega, omega_dot)
    return (beta / omega) * (_vec3("xi", xi) - _vec3("r_vrp", r_vrp))


def vrp_from_momentum_rate(x: Any, l_dot: Any, m: float, omega: float,
                           omega_dot: float) -> np.ndarray:
    """Eq. (7): r_vrp = x − l̇ / (m(ω² − ω̇))."""
    beta = check_frequency(omega, omega_dot)
    if not (np.isfinite(m) and m > 0.0):
        raise DCMInputError(f"mass must be > 0, got {m}")
    return _vec3("x", x) - _vec3("l_dot", l_dot) / (m * beta)


def vrp_from_ecmp(r_ecmp: Any, omega: float, omega_dot: float,
                  g: float = GRAVITY) -> np.ndarray:
    """Eq. (8): r_vrp = r_ecmp + g ẑ / (ω² − ω̇)."""
    beta = check_frequency(omega, omega_dot)
    out = _vec3("r_ecmp", r_ecmp).copy()
    out[2] += g / beta
    return out


def ecmp_from_contact_force(x: Any, f_total: Any, m: float, omega: float,
                            omega_dot: float) -> np.ndarray:
    """Eq. (9): r_ecmp = x − Σf_c / (m(ω² − ω̇)), ``f_total`` = Σf_c [N]."""
    beta = check_frequency(omega, omega_dot)
    if not (np.isfinite(m) and m > 0.0):
        raise DCMInputError(f"mass must be > 0, got {m}")
    return _vec3("x", x) - _vec3("f_total", f_total) / (m * beta)


def frequency_rate_from_height(z: Any, z_ddot: Any, z_ecmp: Any,
                               g: float = GRAVITY) -> np.ndarray:
    """β = ω² − ω̇ = (z̈ + g)/(z − z_ecmp), the vertical row of Eqs. (7)-(8).

    From Eq. (7), z̈ = (ω² − ω̇)(z − z_vrp) and Eq. (8), z_vrp = z_ecmp + g/(ω² − ω̇).
    Works element-wise on arrays (CoM height ``z``, its acceleration ``z_ddot`` and the
    eCMP height ``z_ecmp``).

    Raises:
        DCMFrequencyError: z − z_ecmp ≤ 0 or z̈ ≤ −g somewhere (β ≤ 0).
    """
    z = np.asarray(z, dtype=float)
    dz = z - np.asarray(z_ecmp, dtype=float)
    acc = np.asarray(z_ddot, dtype=float) + g
    if not (np.all(np.isfinite(dz)) and np.all(np.isfinite(acc))):
        raise DCMFrequencyError("CoM height trajectory is not finite")
    if np.any(dz <= 0.0) or np.any(acc <= 0.0):
        raise DCMFrequencyError(
            f"omega^2 - omega_dot would be <= 0: min(z - z_ecmp)={dz.min():.4g} m, "
            f"min(z_ddot + g)={acc.min():.4g} m/s^2 (no flight phases, CoM above the eCMP)")
    return acc / dz


@dataclass(frozen=True)
class DCMTrackerGains:
    """Gains of the DCM PI law, Eq. (19); the gains' meaning, unit and range is their
    :func:`~thor_wbc.params.doc` metadata (``dcm_tracker`` in ``params/wbc_controller.yaml``).

    Attributes:
        dt: controller period [s].
    """

    k_xi: np.ndarray = field(metadata=doc(
        "proportional gain k_ξ of Eq. (19) per axis x, y, z (paper: 2.5, 2.5, 7.5)", "1/s", ge=0))
    k_Xi: np.ndarray = field(metadata=doc("integral gain k_Ξ of Eq. (19) per axis (paper: 0.75)", "1/s²", ge=0))
    integral_limit: np.ndarray = field(metadata=doc(
        "anti-windup bound on |∫(ξ_r − ξ) dt| per axis", "m s", ge=0))
    dt: float

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> "DCMTrackerGains":
        """Build from a params mapping with keys ``k_xi``, ``k_Xi``, ``integral_limit``, ``dt``
        (each gain a scalar or a 3-list)."""
        def axes(key: str) -> np.ndarray:
            v = np.broadcast_to(np.asarray(p[key], dtype=float), (3,)).copy()
            if not np.all(np.isfinite(v)) or np.any(v < 0.0):
                raise DCMInputError(f"DCM tracker '{key}' must be finite and >= 0, got {v}")
            return v
        dt = float(p["dt"])
        if not (np.isfinite(dt) and dt > 0.0):
            raise DCMInputError(f"DCM tracker dt must be > 0, got {dt}")
        return cls(axes("k_xi"), axes("k_Xi"), axes("integral_limit"), dt)


@dataclass(frozen=True)
class DCMCommand:
    """Output of :meth:`DCMTracker.update`.

    Attributes:
        r_vrp: commanded VRP, Eq. (19) [m].
        h_dot: desired centroidal momentum rate [l̇_d; k̇_d] (6,), Eq. (20) [N; Nm].
        xi_dot_d: desired DCM velocity ξ̇_r + k_ξ e + k_Ξ ∫e [m/s].
    """

    r_vrp: np.ndarray
    h_dot: np.ndarray
    xi_dot_d: np.ndarray


@dataclass
class DCMTracker:
    """DCM PI tracking law, Eq. (19) (consistent form), and momentum rate, Eq. (20).

    ``r_vrp = ξ − (ξ̇_r + k_ξ(ξ_r − ξ) + k_Ξ∫(ξ_r − ξ)dt) / (ω − ω̇/ω)`` and
    ``l̇_d = m(ω² − ω̇)(x − r_vrp)``, ``k̇_d = 0``. The integral is clamped per axis to
    ``±integral_limit`` (anti-windup).

    Args:
        gains: :class:`DCMTrackerGains`.
        mass: total robot mass m [kg].
    """

    gains: DCMTrackerGains
    mass: float
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mass) and self.mass > 0.0):
            raise DCMInputError(f"mass must be > 0, got {self.mass}")

    def reset(self) -> None:
        """Zero the integral state (e.g. when a behaviour starts)."""
        self.integral[:] = 0.0

    def update(self, xi: Any, x: Any, xi_r: Any, xi_r_dot: Any, omega: float,
               omega_dot: float) -> DCMCommand:
        """Advance the integral by one period and return the commanded VRP and momentum rate.

        Args:
            xi: measured DCM ξ [m]. x: measured CoM [m].
            xi_r, xi_r_dot: reference DCM [m] and its velocity [m/s].
            omega, omega_dot: reference natural frequency ω [1/s] and ω̇ [1/s²].

        Raises:
            DCMFrequencyError: ω ≤ 0 or ω² − ω̇ ≤ 0.
            DCMInputError: a vector is not finite or not of shape (3,).
        """
        beta = check_frequency(omega, omega_dot)
        xi = _vec3("xi", xi)
        x = _vec3("x", x)
        e = _vec3("xi_r", xi_r) - xi
        g = self.gains
        np.clip(self.integral + e * g.dt, -g.integral_limit, g.integral_limit, out=self.integral)
        xi_dot_d = _vec3("xi_r_dot", xi_r_dot) + g.k_xi * e + g.k_Xi * self.integral
        r_vrp = xi - xi_dot_d * (omega / beta)          # 1/(ω − ω̇/ω) = ω/(ω² − ω̇)
        h_dot = np.zeros(6)
        h_dot[:3] = self.mass * beta * (x - r_vrp)
        return DCMCommand(r_vrp=r_vrp, h_dot=h_dot, xi_dot_d=xi_dot_d)

    def __repr__(self) -> str:
        g = self.gains
        return (f"DCMTracker(k_xi={g.k_xi.tolist()}, k_Xi={g.k_Xi.tolist()}, "
                f"integral={self.integral.round(4).tolist()}, mass={self.mass:.3g} kg)")
