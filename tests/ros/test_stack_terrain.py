"""Walking on terrain the plan does not know, through the separate node processes (SEA drives over
the emulated CAN bus, lockstep), with the parameter files of flat ground: down a 5° ramp with
μ = 0.4 (the footholds' heights and the swing sole's tilt come from the stance sole's plane) and
across a 5° incline. ``scripts/bench.py terrain`` runs every terrain; these are its two cases the
new mechanisms are for."""
from __future__ import annotations

import pytest

from walk_watch import WalkWatch

pytestmark = pytest.mark.ros
NODES = "--nodes=sim_bridge,state_estimator,planner,behavior,wbc_controller"
SEA = "--set=sim_bridge:drive_mode=sea"
PAPER_STRIDE = 0.175


@pytest.mark.slow(minutes=4)
@pytest.mark.parametrize("terrain", ["slope=-5,friction=0.4", "incline=5,direction=90,friction=0.4"])
def test_the_papers_gait_walks_10_steps_on_a_5_degree_slope_with_low_friction(stack, probe, capsys, terrain):
    stack(NODES, SEA, f"--terrain={terrain}")
    watch = WalkWatch(probe)
    watch.wait_standing()
    r = watch.walk((9 * PAPER_STRIDE, 0.0, 0.0), wall_timeout=700.0)
    with capsys.disabled():
        print(f"\n[terrain] {terrain}, paper gait, SEA drives over CAN, lockstep: " + r.line("10 steps"))
    assert r.done and r.final_state.startswith("stand/"), f"final state {r.final_state}; {r.messages[-6:]}"
    assert r.steps == 10 and len(r.heel_strikes) == r.steps, r.messages
    assert r.goal_distance <= 0.05 and abs(r.goal_yaw) <= 3.0, r.line("walk")
    assert r.foothold_error_max <= 0.03, r.heel_strikes
    assert r.qp_fallbacks <= 0.001 * r.ticks, r.line("walk")
