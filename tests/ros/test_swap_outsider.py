"""A state estimator written by an outsider from the docs alone (``tests/nodes/truth_estimator.py``:
ground truth, no import of the project's estimator) is swapped in: the stack stands, balances on
one foot and survives a 20 N s push, as with ours."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from stack_eval import StackEvaluator
from test_stack_balance import _push, _request, _run

pytestmark = pytest.mark.ros
TRUTH = Path(__file__).resolve().parents[1] / "nodes" / "truth_estimator.py"


@pytest.mark.slow(minutes=3)
def test_an_outsiders_estimator_stands_balances_on_one_foot_and_survives_a_20Ns_push(stack, probe):
    run = stack("--nodes=sim_bridge,state_estimator,behavior,wbc_controller",
                f"--swap=state_estimator={sys.executable} {TRUTH}")
    assert "swapped" in run.text()
    ev = StackEvaluator(probe)
    assert probe.spin_until(lambda: ev.behavior_state == "double_support", 60)
    ev.window()
    w = _run(probe, ev, 2.0, 200)
    assert not w.fell, w.line("fell in double support")
    _request(probe, "stand_left")
    assert probe.spin_until(lambda: ev.behavior_state == "single_support_left", 200), ev.behavior_state
    w = _run(probe, ev, 2.0, 200)
    assert not w.fell and ev.behavior_state == "single_support_left", w.line("on one foot")
    _push(probe, 200.0, 0.1)                                  # 20 N s from behind at the pelvis
    w = _run(probe, ev, 4.0, 300)
    print(w.line("after a 20 N s push on one foot"))
    assert not w.fell, w.line("fell after the push")
    assert ev.behavior_state in ("single_support_left", "double_support") or ev.behavior_state.startswith(
        ("capture", "shifting", "lowering")), ev.behavior_state
