"""Convert the floating-base state between MuJoCo and pinocchio conventions.

The configuration q = [q_0; q_n] of Eq. (1) (q_0: the 6-DOF floating base, q_n: the n joint
angles) is stored differently by the two libraries that read ``thor.xml``:

=================  ==============================  ==========================================
quantity           MuJoCo (``qpos``, ``qvel``)     pinocchio (``q``, ``v``)
=================  ==============================  ==========================================
base position      world frame, qpos[0:3]          world frame, q[0:3]
base orientation   quaternion (w, x, y, z)         quaternion (x, y, z, w)
base linear vel.   world frame, qvel[0:3]          LOCAL pelvis frame, v[0:3]
base angular vel.  LOCAL pelvis frame, qvel[3:6]   LOCAL pelvis frame, v[3:6]
joints             qpos[7:], qvel[6:]              q[7:], v[6:] (same order)
=================  ==============================  ==========================================
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


class StateError(ValueError):
    """A configuration or velocity vector has the wrong shape, non-finite entries or a bad quaternion."""


QUAT_NORM_TOLERANCE = 1e-3
"""|‖quaternion‖ - 1| above this is rejected (an estimator bug, not round-off)."""


def _as_state(qpos: ArrayLike, qvel: ArrayLike, what: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    q = np.array(qpos, dtype=np.float64)  # copies: callers' arrays are never modified
    v = np.array(qvel, dtype=np.float64)
    if q.ndim != 1 or v.ndim != 1 or q.shape[0] < 7 or q.shape[0] != v.shape[0] + 1:
        raise StateError(f"{what}: expected 1-D vectors with len(q) = len(v) + 1 >= 7, got shapes {q.shape}, {v.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise StateError(f"{what}: non-finite entries in q {np.flatnonzero(~np.isfinite(q))} "
                         f"or v {np.flatnonzero(~np.isfinite(v))}")
    return q, v


def _unit(quat_xyzw: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    norm = float(np.linalg.norm(quat_xyzw))
    if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
        raise StateError(f"{what}: base quaternion norm {norm:.6g} is not 1 (tolerance {QUAT_NORM_TOLERANCE})")
    return quat_xyzw / norm


def _rotate(quat_xyzw: NDArray[np.float64], vec: NDArray[np.float64], inverse: bool) -> NDArray[np.float64]:
    """R(quat) @ vec, or R(quat).T @ vec when ``inverse``; quat is a unit (x, y, z, w)."""
    u = -quat_xyzw[:3] if inverse else quat_xyzw[:3]
    w = quat_xyzw[3]
    t = 2.0 * np.cross(u, vec)
    return vec + w * t + np.cross(u, t)


def mujoco_to_pinocchio(qpos: ArrayLike, qvel: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return pinocchio (q, v) for MuJoCo (qpos, qvel) of a model whose first joint is free.

    The quaternion is reordered (w,x,y,z) -> (x,y,z,w) and normalized; the base linear
    velocity is rotated from the world into the pelvis frame.

    Raises:
        StateError: bad shapes, NaN/inf, or a quaternion norm far from 1.
    """
    q, v = _as_state(qpos, qvel, "mujoco_to_pinocchio")
    quat = _unit(np.array((q[4], q[5], q[6], q[3])), "mujoco_to_pinocchio")
    q[3:7] = quat
    v[0:3] = _rotate(quat, v[0:3], inverse=True)
    return q, v


def pinocchio_to_mujoco(q: ArrayLike, v: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return MuJoCo (qpos, qvel) for pinocchio (q, v); inverse of :func:`mujoco_to_pinocchio`.

    Raises:
        StateError: bad shapes, NaN/inf, or a quaternion norm far from 1.
    """
    qpos, qvel = _as_state(q, v, "pinocchio_to_mujoco")
    quat = _unit(qpos[3:7].copy(), "pinocchio_to_mujoco")
    qpos[3] = quat[3]
    qpos[4:7] = quat[:3]
    qvel[0:3] = _rotate(quat, qvel[0:3], inverse=False)
    return qpos, qvel
