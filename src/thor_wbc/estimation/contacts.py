"""Support contacts of the estimator: the latched contact points of Eq. (28).

Contact points are the four sole corners per foot (``thor_wbc.robot.CONTACT_SITES``). A point's
world position ⁰p_c is latched when it becomes active (touchdown, or at start) and kept while it
stays active, as the paper's "constant during each support phase, updated following heel-strike".
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from thor_wbc.estimation.errors import ContactNameError
from thor_wbc.robot import CONTACT_NAMES

FOOT_OF_CONTACT: NDArray[np.int_] = np.array([0] * 4 + [1] * 4)
"""Foot index (0 left, 1 right) of each point of :data:`CONTACT_NAMES`."""


def requested_mask(names: Sequence[str], active: Sequence[bool]) -> NDArray[np.bool_]:
    """(8,) mask of :data:`CONTACT_NAMES` requested active; points not named are inactive.

    Raises:
        ContactNameError: lengths differ or a name is not a known contact point.
    """
    if len(names) != len(active):
        raise ContactNameError(f"contact request has {len(names)} names but {len(active)} active flags")
    unknown = [n for n in names if n not in CONTACT_NAMES]
    if unknown:
        raise ContactNameError(f"unknown contact point(s) {unknown}; known: {list(CONTACT_NAMES)}")
    mask = np.zeros(len(CONTACT_NAMES), dtype=bool)
    for name, on in zip(names, active):
        mask[CONTACT_NAMES.index(name)] = bool(on)
    return mask


class ContactLatch:
    """Active set and latched world positions of the contact points (Eq. 28).

    Attributes:
        active: (8,) points in support this tick.
        latched: (8, 3) latched world positions ⁰p_c (meaningful where ``active``).
    """

    def __init__(self) -> None:
        n = len(CONTACT_NAMES)
        self.active = np.zeros(n, dtype=bool)
        self.latched = np.zeros((n, 3))
        self._kept = np.zeros(n, dtype=bool)
        self._new = np.zeros(n, dtype=bool)
        self._diff = np.zeros((n, 3))

    def reset(self, active: NDArray[np.bool_], pelvis: NDArray[np.float64], offsets: NDArray[np.float64]) -> None:
        """Latch ``active`` points at ``pelvis + offsets`` (start of the estimate)."""
        np.copyto(self.active, active)
        np.add(pelvis, offsets, out=self.latched)

    def update(self, effective: NDArray[np.bool_], offsets: NDArray[np.float64],
               pelvis_predicted: NDArray[np.float64], pelvis_out: NDArray[np.float64]) -> bool:
        """Eq. (28): pelvis position from the points that stay active; latch the new ones.

        ⁰p_pelvis = mean over kept points of (⁰p_c − ⁰R_p ᵖr_c), where ``offsets`` holds
        ⁰R_p ᵖr_c (pelvis-to-point vectors from forward kinematics, world axes). Without a kept
        point (flight, or all points new at once) ``pelvis_predicted`` is used. Newly active
        points are latched at ⁰p_pelvis + offset.

        Args:
            effective: (8,) points active this tick.
            offsets: (8, 3) pelvis-to-point vectors in world axes [m].
            pelvis_predicted: (3,) pelvis position propagated with the last velocity [m].
            pelvis_out: (3,) receives the pelvis position [m].

        Returns:
            True when the pelvis came from leg kinematics (at least one kept point).
        """
        kept, new = self._kept, self._new
        np.logical_and(effective, self.active, out=kept)
        np.greater(effective, self.active, out=new)
        n_kept = np.count_nonzero(kept)
        if n_kept:
            # masked sums over the rows instead of boolean indexing (no per-tick allocations)
            np.subtract(self.latched, offsets, out=self._diff)
            np.add.reduce(self._diff, axis=0, where=kept[:, None], out=pelvis_out)
            pelvis_out /= n_kept
        else:
            np.copyto(pelvis_out, pelvis_predicted)
        if np.count_nonzero(new):
            np.add(pelvis_out, offsets, out=self.latched, where=new[:, None])
        np.copyto(self.active, effective)
        return n_kept > 0
