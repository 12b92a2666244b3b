"""scripts/bench.py terrain: a case's figures from its runs, and its published JSON keys."""
from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from thor_wbc.params import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "scripts"))
from benchmarks import terrain  # noqa: E402
from benchmarks.terrain_bag import RunFigures  # noqa: E402


def _run(**kw) -> RunFigures:
    r = RunFigures(walked=True, steps=10, goal_error=0.02, heel_strikes=[0.01, 0.015], slip_max=0.002,
                   support_tilt_max=0.01, cop_error=np.array([0.01, 0.02, math.nan, 0.03]))
    for k, v in kw.items():
        setattr(r, k, v)
    return r


def test_a_case_is_the_share_of_its_runs_walked_with_the_worst_figures():
    c = terrain.summarize_case("terrain_walk", [(_run(), ""), (_run(goal_error=0.2), ""), (_run(safe=True), ""),
                                                (None, "demo exit 1")])
    assert c["success"] == pytest.approx(0.25) and c["runs"] == 4
    assert c["cop_error_max_m"] == pytest.approx(0.03) and c["cop_error_p95_m"] <= 0.03
    assert c["foothold_error_max_m"] == pytest.approx(0.015) and c["goal_error_max_m"] == pytest.approx(0.2)
    assert "cm from the goal" in c["why"] and "safe mode" in c["why"] and "demo exit 1" in c["why"]
    assert set(terrain.CASE_KEYS) <= set(c)


def test_the_board_counts_standing_and_every_case_has_a_demo_scenario():
    board = terrain.summarize_case("balance_board", [(_run(walked=False, goal_error=math.nan), "")])
    assert board["success"] == 1.0 and board["goal_error_max_m"] is None
    from demo_scenarios import SCENARIOS
    assert "deck_hose" in terrain.CASES and all(s in SCENARIOS for s, _ in terrain.CASES.values())
