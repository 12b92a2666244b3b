"""Exceptions raised by the whole-body QP (Sec. 3)."""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from thor_wbc.wbc.result import WbcResult


class WbcError(Exception):
    """Base class of every whole-body-controller error."""


class WbcInputError(WbcError, ValueError):
    """Bad input: NaN/inf state or target, wrong shape, unknown frame or joint, bad parameter."""


class WbcSolveError(WbcError):
    """The QP was not solved to the required accuracy (infeasible, iteration limit, inaccurate).

    Attributes:
        result: the :class:`~thor_wbc.wbc.result.WbcResult` of the failed tick (status and
            accuracy figures filled; its arrays must not be sent to the robot).
    """

    def __init__(self, message: str, result: "WbcResult") -> None:
        super().__init__(message)
        self.result = result
