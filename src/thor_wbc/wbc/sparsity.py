"""Structural sparsity of the QP matrices, from the kinematic tree (fixed for all configurations).

``H[i, j]`` can be non-zero only if the joints owning DOFs ``i`` and ``j`` lie on one
branch (one supports the other); a frame's Jacobian can be non-zero only in the DOFs of
the joints supporting it. OSQP is set up once with these patterns.
"""
from __future__ import annotations

from typing import Any

import numpy as np


def _joint_of_dof(model: Any) -> np.ndarray:
    owner = np.empty(model.nv, dtype=np.intp)
    for jid in range(1, model.njoints):
        owner[model.idx_vs[jid]: model.idx_vs[jid] + model.nvs[jid]] = jid
    return owner


def inertia_pattern(model: Any) -> np.ndarray:
    """(nv, nv) bool: True where the joint-space inertia H can be non-zero."""
    owner = _joint_of_dof(model)
    support = np.zeros((model.njoints, model.njoints), dtype=bool)
    for jid in range(model.njoints):
        support[jid, list(model.supports[jid])] = True
    joint_pair = support | support.T
    return joint_pair[np.ix_(owner, owner)]


def frame_dof_pattern(model: Any, frame_id: int) -> np.ndarray:
    """(nv,) bool: True for the DOFs whose motion moves frame ``frame_id`` (Jacobian columns)."""
    owner = _joint_of_dof(model)
    parent = model.frames[frame_id].parentJoint
    return np.isin(owner, list(model.supports[parent]))
