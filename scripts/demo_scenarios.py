"""The scenarios of ``scripts/demo.py`` (``--scenario``): which nodes run, their parameter
overrides, the terrain it runs on unless ``--terrain`` names another (``terrain``, a spec of
:func:`sim_bridge.terrain.parse_terrain_spec`), and the operator's timeline on sim time."""
from __future__ import annotations

from dataclasses import dataclass

STACK = ("sim_bridge", "state_estimator", "planner", "behavior", "wbc_controller")
SEA = {"drive_mode": "sea"}
PAPER_STRIDE = 0.175
"""The paper's walking experiment (Sec. 6.2): 3.5 s steps (params/planner.yaml), 0.175 m stride."""
TERRAIN_STEPS = 10
TERRAIN_GOAL = PAPER_STRIDE * (TERRAIN_STEPS - 1)
"""10 steps straight ahead, the last squaring the feet up [m]."""
AIM_SWEEP = ((0.39, -0.29, 0.025), (0.39, -0.14, 0.025), (0.39, -0.14, 0.175), (0.39, -0.29, 0.175), (0.49, -0.24, 0.075))
"""The deck's aiming sweep: right palm targets in the pelvis heading frame [m], 10-20 cm apart (the
palm hangs at about (0.14, -0.29, -0.13) before: the first move, 30 cm, gets 4 s, the others 2.5 s)."""


@dataclass(frozen=True)
class Step:
    """At sim time ``after`` seconds past the previous step (or once ``until`` holds), do ``action``."""

    label: str
    after: float
    action: tuple = ()
    until: str | None = None  # behaviour state ("state" or "behaviour/state") to wait for
    timeout: float = 15.0


WALK_GAIT = "1.2 s steps, 0.175 m"
"""The walking scenario's gait (params/planner.yaml has the paper's 3.5 s steps; this one is faster)."""


def _terrain_walk(stand: str, walk: str) -> tuple[Step, ...]:
    """Stand 1.5 s, then :data:`TERRAIN_STEPS` of the paper's gait straight ahead until standing again."""
    return (Step(stand, 1.5),
            Step(f"goal {TERRAIN_GOAL:.3f} m ahead: {TERRAIN_STEPS} steps of the paper's gait (3.5 s, 0.175 m)",
                 0.0, ("goal", TERRAIN_GOAL, 0.0, 0.0), until="walk/double_support"),
            Step(walk, 0.0, until="stand/double_support", timeout=3.5 * TERRAIN_STEPS + 20.0))


SCENARIOS = {
    "walk": {
        "nodes": STACK,
        "overrides": {"planner": {"footsteps.step_duration": "1.2", "footsteps.final_double_support_duration": "0.45"}},
        "steps": (
            Step("stand in double support", 1.5),
            Step("goal 2 m ahead (/goal_pose)", 0.0, ("goal", 2.0, 0.0, 0.0), until="walk/swing_left"),
            Step("walk", 4.0),
            Step("wait for a left swing", 0.0, until="walk/swing_left"),
            Step("then for the right swing", 0.0, until="walk/swing_right"),
            Step("mid swing", 0.3),
            Step("push: 15 N s from the left at the pelvis (150 N for 0.1 s, -y)", 0.0,
                 ("push", "pelvis", (0.0, 0.0, 0.0), (0.0, -150.0, 0.0), 0.1)),
            Step("adjusted step and on to the goal", 0.0, until="stand/double_support", timeout=40.0),
            Step("stand", 1.0),
            Step("goal: turn 90 degrees to the left in place", 0.0, ("goal", 2.0, 0.0, 1.5708),
                 until="walk/swing_left"),
            Step("turn", 0.0, until="stand/double_support", timeout=40.0),
            Step("stand", 1.5),
        ),
    },
    "walk_short": {
        "nodes": STACK,
        "overrides": {"planner": {"footsteps.step_duration": "1.2", "footsteps.final_double_support_duration": "0.45"}},
        "steps": (
            Step("stand in double support", 1.0),
            Step("goal 0.5 m ahead (/goal_pose)", 0.0, ("goal", 0.5, 0.0, 0.0), until="walk/swing_left"),
            Step("walk", 0.0, until="stand/double_support", timeout=30.0),
            Step("stand", 0.5),
        ),
    },
    "stand_push": {
        "nodes": STACK, "overrides": {},
        "steps": (
            Step("stand in double support", 2.0),
            Step("shift onto the left foot", 0.0, ("behavior", "stand_left"), until="single_support_left"),
            Step("balance on one foot", 2.0),
            Step("push: 25 N s at the back of the pelvis (250 N for 0.1 s, +x)", 0.0,
                 ("push", "pelvis", (-0.1, 0.0, 0.0), (250.0, 0.0, 0.0), 0.1)),
            Step("recover on one foot", 4.0),
            Step("push: 30 N s from the left, towards the lifted foot (300 N for 0.1 s, -y)", 0.0,
                 ("push", "pelvis", (0.0, 0.1, 0.0), (0.0, -300.0, 0.0), 0.1)),
            Step("capture step, back in double support", 0.0, until="double_support"),
            Step("stand", 2.0),
        ),
    },
    "fall_reset": {
        "nodes": STACK, "overrides": {},
        "steps": (
            Step("stand in double support", 2.0),
            Step("push: 60 N s from the left (600 N for 0.1 s, -y), more than a stance can catch", 0.0,
                 ("push", "pelvis", (0.0, 0.1, 0.0), (0.0, -600.0, 0.0), 0.1)),
            Step("falls: behaviour to safe damping", 0.0, until="safe"),
            Step("lie on the floor", 1.5),
            Step("reset: /sim/reset, /state_estimator/reset, stand_double", 0.0, ("reset",),
                 until="double_support"),
            Step("stand again", 3.0),
        ),
    },
    "terrain_walk": {
        "nodes": STACK, "overrides": {"sim_bridge": SEA}, "terrain": "loose=2e4",
        "steps": (*_terrain_walk("stand in double support", "walk"), Step("stand", 1.5)),
    },
    "balance_board": {
        "nodes": STACK, "overrides": {"sim_bridge": SEA}, "terrain": "balance_board=0.1",
        "steps": (Step("stand on the balance board in double support", 30.0),),
    },
    "deck": {
        "nodes": STACK, "overrides": {"sim_bridge": {**SEA, "hand_load.right": "2.0"}},
        "terrain": "incline=5,direction=45,friction=0.4",
        "steps": (
            *_terrain_walk("stand on the 5 deg, mu 0.4 deck holding 2 kg in the right hand", "walk across the deck"),
            Step("stand", 2.0),
            *(Step(f"aim: right palm to ({x:.2f}, {y:.2f}, {z:.2f}) m in the pelvis frame", 2.5 if k else 4.0,
                   ("hand", "right", (x, y, z))) for k, (x, y, z) in enumerate(AIM_SWEEP)),
            Step("release the hand", 2.0, ("behavior", "release_hands")),
        ),
    },
    "hang": {
        "nodes": ("sim_bridge", "state_estimator", "planner", "gravity_comp"),
        "overrides": {"sim_bridge": {"fixed_base": "true"}},
        "steps": (Step("hang under gravity compensation", 6.0),),
    },
}


