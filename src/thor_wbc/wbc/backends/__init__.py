"""QP backends behind one interface: OSQP (design) and DAQP (exact, dense)."""
from thor_wbc.wbc.backends.base import (INFINITY, BackendSolution, BackendStatus, QPBackend,
                                        QPProblem)
from thor_wbc.wbc.backends.daqp_backend import DaqpBackend
from thor_wbc.wbc.backends.osqp_backend import OsqpBackend

__all__ = ["INFINITY", "BackendSolution", "BackendStatus", "QPBackend", "QPProblem",
           "DaqpBackend", "OsqpBackend"]
