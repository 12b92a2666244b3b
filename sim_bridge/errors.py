"""Exceptions of the simulation bridge: every rejected request carries a readable reason."""
from __future__ import annotations


class SimRequestError(ValueError):
    """An operator/test request (push, terrain, hand load, command) is malformed or out of range.

    The message is the reason returned in the service response; the simulation state is
    left unchanged.
    """


class SimConfigError(ValueError):
    """A parameter of the simulation (params/sim_bridge.yaml) is missing or inconsistent."""
