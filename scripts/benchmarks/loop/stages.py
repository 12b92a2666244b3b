"""What the loop's work costs on this machine with no ROS in between.

* :func:`machine_reference_us`: the whole-body QP tick in this one process (``bench.py wbc``'s
  8-contact case), the machine's speed reference printed with the real-time figures.
* :func:`in_process_stages_us`: each stage of the loop (simulator, estimator, behaviour,
  controller) as function calls in :class:`sim_bridge.closed_loop.ClosedLoop`, timed through
  its :meth:`~sim_bridge.closed_loop.ClosedLoop.time_stages`.
"""
from __future__ import annotations

import numpy as np

REFERENCE_TICKS = 200
"""Whole-body QP ticks timed in this process as the machine's speed reference."""
README_REFERENCE_US = 465.0
"""That reference on the machine where the README's real-time figures were measured."""
IN_PROCESS_SECONDS = 2.0
"""Sim time of the in-process stage timing (after 0.5 s of settling)."""
NODE_STAGES = {"sim_bridge": "sim", "state_estimator": "estimator", "behavior": "behavior",
               "wbc_controller": "controller"}
"""Each node of the loop and the :data:`sim_bridge.closed_loop.STAGES` entry that does its work in one process."""


def machine_reference_us() -> float:
    """Median whole-body QP tick [µs] in this process, 8 contacts (``bench.py wbc``'s case)."""
    from benchmarks.wbc import run_case
    return run_case(8, REFERENCE_TICKS, warmup=20)["median_us"]


def in_process_stages_us(seconds: float = IN_PROCESS_SECONDS) -> dict[str, float]:
    """Median wall time per call [µs] of each node's stage of the loop with no ROS in between.

    ``ClosedLoop("ideal")`` (the same cores as the four nodes, as function calls) stands for
    ``seconds`` of sim time at the params' rate; every tick runs all four stages. What a node
    adds to its stage in the ROS graph is messaging and waiting for a CPU.
    """
    from sim_bridge.closed_loop import ClosedLoop

    loop = ClosedLoop("ideal")
    try:
        loop.run(0.5)
        times = loop.time_stages()
        loop.run(seconds)
    finally:
        loop.close()
    return {node: float(np.median(times[stage])) * 1e-3 for node, stage in NODE_STAGES.items()}
