"""Walking through the separate node processes (sim_bridge with SEA drives over the emulated CAN
bus, state_estimator, planner, behavior, wbc_controller) in lockstep: goals on ``/goal_pose``,
the paper's gait (Sec. 6.2), turning, side and backward steps, heel strike from the sole F/T,
an early touchdown on a block, toe-off, pushes caught by adjusted steps, and real time.

Every walk prints its figures (footholds, goal error, DCM RMS error, QP fallbacks) so CI logs
show them. Ground truth is not read by any node.
"""
from __future__ import annotations

import math

import pytest

from walk_watch import WalkWatch, push

pytestmark = pytest.mark.ros
NODES = "--nodes=sim_bridge,state_estimator,planner,behavior,wbc_controller"
SEA = "--set=sim_bridge:drive_mode=sea"
PAPER_STRIDE = 0.175


def _reached(r, goal_tol: float = 0.05, yaw_tol: float = 3.0, foothold_tol: float = 0.02) -> None:
    assert r.done, f"walk not done: final state {r.final_state}; messages: {r.messages[-6:]}"
    assert len(r.heel_strikes) == r.steps, f"{len(r.heel_strikes)} heel strikes for {r.steps} steps: {r.messages}"
    assert r.goal_distance <= goal_tol and abs(r.goal_yaw) <= yaw_tol, r.line("walk")
    assert r.foothold_error_max <= foothold_tol, f"{r.heel_strikes}"
    assert r.qp_fallbacks <= 0.001 * r.ticks, r.line("walk")


@pytest.mark.slow(minutes=3)
def test_the_papers_gait_walks_10_steps_to_its_goal(stack, probe, capsys):
    """Sec. 6.2: 3.5 s steps, 37.5 % double support, 0.175 m stride, 0.09 m apex (params/planner.yaml)."""
    stack(NODES, SEA)
    watch = WalkWatch(probe)
    watch.wait_standing()
    r = watch.walk((9 * PAPER_STRIDE, 0.0, 0.0), wall_timeout=600.0)
    with capsys.disabled():
        print("\n[walk] paper gait, SEA drives over CAN, lockstep: " + r.line("10 steps"))
    assert r.steps == 10
    _reached(r)
    assert r.toe_offs >= 1, "the paper's stride needs toe-off of the trailing foot"


@pytest.mark.slow(minutes=8)
def test_turns_90_degrees_steps_sideways_and_backwards_to_each_goal(stack, probe, capsys):
    """The paper's gait (with 1.2 s steps the turn ends 6 deg short: docs/experiments/walking.md)."""
    stack(NODES, SEA)
    watch = WalkWatch(probe)
    watch.wait_standing()
    for name, goal in (("turn 90 deg in place", (0.0, 0.0, math.pi / 2)),
                       ("0.5 m to the side", (-0.5, 0.0, math.pi / 2)),
                       ("0.5 m backward", (-0.5, -0.5, math.pi / 2))):
        r = watch.walk(goal, wall_timeout=900.0)
        with capsys.disabled():
            print(f"\n[walk] paper gait, SEA: {r.line(name)}")
        _reached(r)
        watch.wait_standing()


@pytest.mark.slow(minutes=2)
def test_an_early_touchdown_on_a_3cm_block_and_pushes_in_single_support_are_survived(stack, probe, capsys):
    """The right foot's 2nd landing is on a 3 cm block the plan does not know; a 15 N s push from
    the side in the 4th step's swing and a 20 N s push from behind in the 6th are caught by moved
    landing points; the walk still ends at its goal."""
    stack(NODES, SEA, "--set=sim_bridge:terrain.name=block", "--set=sim_bridge:terrain.parameter=0.03")
    watch = WalkWatch(probe)
    watch.wait_standing()
    pushes = {4: (0.0, -150.0, 0.0), 6: (200.0, 0.0, 0.0)}    # N for 0.1 s: 15 and 20 N s
    done: dict[int, float] = {}

    def during(w: WalkWatch) -> None:
        if not w.status or w.status[-1].behavior != "walk":
            return
        m = w.status[-1]
        k = m.step_index
        if k in pushes and k not in done and m.state.startswith("swing") and m.time_in_state > 0.6:
            side = m.state.split("_")[-1]
            fx, fy, fz = pushes[k]
            if fy and side == "left":
                fy = -fy                                         # from the stance side, towards the swing foot
            done[k] = w.sim_time
            push(probe, (fx, fy, fz), 0.1)

    r = watch.walk((9 * PAPER_STRIDE, 0.0, 0.0), wall_timeout=700.0, during=during)
    with capsys.disabled():
        print(f"\n[walk] block + pushes at steps {sorted(done)}, SEA: " + r.line("10 steps"))
    assert sorted(done) == [4, 6], f"pushes given in steps {sorted(done)}"
    swings = [round(d, 3) for _, d in r.swings]
    with capsys.disabled():
        print(f"[walk] swing durations (s): {swings}; landings: {r.heel_strikes}")
    assert r.heel_strikes and r.heel_strikes[0][0] == "left", "a straight walk opens with the default (left) foot"
    k = _first_landing_on_block(r.heel_strikes)
    others = sorted(swings[:k] + swings[k + 1:])
    assert swings[k] < others[len(others) // 2] - 0.05, "the step onto the block touched down as early as the rest"
    assert r.adjustments >= 1, "no landing point was moved after the pushes"
    _reached(r, foothold_tol=0.05)


def _first_landing_on_block(heel_strikes) -> int:
    """Index of the first landing whose sole (0.25 x 0.125 m, params/planner.yaml) overlaps the block."""
    from thor_wbc.params import load_params

    block = load_params("sim_bridge")["terrain"]["block"]
    (cx, cy), (hx, hy) = block["center"], block["half_size"]
    for i, (_side, x, y, _err) in enumerate(heel_strikes):
        if abs(x - cx) < hx + 0.125 and abs(y - cy) < hy + 0.0625:
            return i
    raise AssertionError(f"no landing on the block at {block}: {heel_strikes}")


# 400 Hz with SEA drives over CAN is the highest rate that keeps up on 2 cores, so it has no
# margin: a VM whose speed drops after the time scale is measured can make the controller overrun
# (QP fallbacks, then safe mode). One rerun, shown as R in the report; the margin is issue 22's.
@pytest.mark.flaky(reruns=1)
@pytest.mark.alone
def test_the_papers_gait_walks_10_steps_in_real_time(stack, probe, capsys):
    """``run_stack.py --realtime`` (SEA drives over CAN) at 400 Hz, the highest rate with SEA drives
    that ``bench.py loop --sustained`` finds keeping up (a slower machine runs slowed by its QP-tick
    ratio, as the real-time stand test does): plans and replans arrive while the loop runs on, not
    in lockstep."""
    from benchmarks.loop.stages import README_REFERENCE_US, machine_reference_us

    scale = min(1.0, README_REFERENCE_US / machine_reference_us())
    stack(NODES, SEA, "--realtime", "--rate-hz=400", f"--time-scale={scale:.3f}")
    watch = WalkWatch(probe)
    watch.wait_standing()
    r = watch.walk((9 * PAPER_STRIDE, 0.0, 0.0), wall_timeout=60.0 / scale + 60.0)
    with capsys.disabled():
        print(f"\n[walk] paper gait in real time (400 Hz, time scale {scale:.2f}), SEA: " + r.line("10 steps"))
    assert r.steps == 10
    _reached(r, foothold_tol=0.03)
