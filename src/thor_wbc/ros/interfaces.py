"""The topic contract of the stack: every node's topics, types, rates and QoS, in one table.

This module is the single source of truth. ``docs/interfaces.md`` is generated from it
(``scripts/gen_interface_doc.py``; a test fails when the two differ) and the topic-level
tests check running nodes against it. A replacement for any node (``run_stack.py --swap``)
must publish and subscribe exactly what its row says.

QoS names: ``stream`` = reliable, keep-last ``qos.STREAM_DEPTH``, volatile (lossless in lockstep);
``latched`` = reliable, keep-last 1, transient-local (late joiners get the last message);
``status`` = reliable, keep-last 10, volatile, low rate; ``plans`` = reliable, keep-last
``qos.PLANS_DEPTH``, transient-local (the last few plans, latched).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    """One topic of a node's contract.

    Attributes:
        name: absolute topic name.
        type: ROS interface type, e.g. ``"sensor_msgs/msg/JointState"``.
        qos: one of ``"stream"``, ``"latched"``, ``"status"``, ``"plans"``.
        rate: human-readable rate, e.g. ``"control rate (500 Hz)"``.
        description: what it carries.
    """

    name: str
    type: str
    qos: str
    rate: str
    description: str


@dataclass(frozen=True)
class Service:
    name: str
    type: str
    description: str


@dataclass(frozen=True)
class NodeInterface:
    """A node's row of the contract.

    Attributes:
        name: ROS node name (also its section in the params files).
        module: Python module started with ``python -m``.
        publishes / subscribes / services / actions: its part of the contract (an action's ``type``
            is its action type, e.g. ``"thor_msgs/action/WalkTo"``).
        ready_topic: a published topic whose first message means the node is up.
    """

    name: str
    module: str
    summary: str
    publishes: tuple[Topic, ...] = ()
    subscribes: tuple[Topic, ...] = ()
    services: tuple[Service, ...] = ()
    ready_topic: str | None = None
    actions: tuple[Service, ...] = ()


CONTROL_RATE = "500 Hz (sim_bridge control_rate_hz)"


INPUT_REJECTED = "input rejected: "
"""Marker of a node's log line that refuses a message of another node's (``input_rejected``): the
runner names the publisher from it (``StackRunner``), so a malformed input never stalls silently."""


def input_rejected(topic: str, why: str) -> str:
    """The log line of a node that refuses a message on ``topic`` because ``why`` (name the field)."""
    return f"{INPUT_REJECTED}{topic}: {why}"


def decimated(node: str, parameter: str, realtime_hz: int) -> str:
    """Rate of an output sent at most every ``parameter`` [s] of ``node``: 0 (every sample) in lockstep,
    ``1 / realtime_hz`` in real time (``runner.REALTIME_OVERRIDES``; a test keeps the two equal)."""
    return f"{CONTROL_RATE}; real time {realtime_hz} Hz ({node} {parameter})"


CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "stream", decimated("sim_bridge", "clock_period", 100),
              "simulation time")
JOINT_STATES = Topic("/joint_states", "sensor_msgs/msg/JointState", "stream", CONTROL_RATE,
                     "encoder positions [rad] (quantised, noisy), velocities [rad/s], load-cell joint torques [Nm]")
IMU = Topic("/imu", "sensor_msgs/msg/Imu", "stream", CONTROL_RATE,
            "pelvis AHRS: orientation, angular velocity [rad/s], linear acceleration [m/s^2], frame imu")
FT_LEFT = Topic("/ft/left", "geometry_msgs/msg/WrenchStamped", "stream", CONTROL_RATE,
                "left sole F/T sensor wrench on the sole, frame l_ft [N, Nm]")
FT_RIGHT = Topic("/ft/right", "geometry_msgs/msg/WrenchStamped", "stream", CONTROL_RATE,
                 "right sole F/T sensor wrench, frame r_ft [N, Nm]")
TRUTH_ODOM = Topic("/ground_truth/odom", "nav_msgs/msg/Odometry", "stream",
                   decimated("sim_bridge", "ground_truth_period", 100),
                   "true pelvis pose and twist (evaluation only: no controller reads it)")
TRUTH_COM = Topic("/ground_truth/com", "geometry_msgs/msg/PointStamped", "stream",
                  decimated("sim_bridge", "ground_truth_period", 100),
                  "true centre of mass, world frame (evaluation only)")
PUSH_ARROW_M_PER_N = 0.002
"""Length of a ``/sim/pushes`` arrow per newton of push force [m/N]."""
PUSHES = Topic("/sim/pushes", "visualization_msgs/msg/Marker", "latched", "on push",
               "every accepted /sim/push as an ARROW marker (evaluation only): stamp = sim time it starts "
               "acting, lifetime = its duration, ns = the body, points = [tail, application point] in the world "
               f"at the start, tail = point - {PUSH_ARROW_M_PER_N * 1000:g} mm/N x force; text = the reply")
DRIVE_DIAG = Topic("/drives/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "status", "10 Hz",
                   "drive states, faults, CAN bus load and latency")
DRIVE_STATE = Topic("/drives/state", "diagnostic_msgs/msg/DiagnosticArray", "latched", "on change",
                    "the drives' mode as it changes: level 0 ok (impedance), 1 safe damping or degraded (a "
                    "limp_on_loss drive lost and alone in damping, the rest running), 2 latched fault; "
                    "message = why (e.g. 'safe damping: command timeout'); stamp = the sim time of the change")
JOINT_COMMAND = Topic("/joint_command", "thor_msgs/msg/JointCommand", "stream", CONTROL_RATE,
                      "torque/velocity setpoints for the drives, keyed by the sensor stamp they answer")
RUN_UNTIL = Topic("/sim/run_until", "rosgraph_msgs/msg/Clock", "latched", "on demand",
                  "lockstep.gated: the sim steps only up to this sim time (a scripted operator holds the sim "
                  "while it acts, so every run takes its requests at the same sample)")
ROBOT_STATE = Topic("/state/robot", "thor_msgs/msg/RobotState", "stream", CONTROL_RATE,
                    "estimated base/joint state, CoM, DCM, momentum (eqs. 28-30); DCM and omega NaN while the "
                    "robot is down (CoM below min_com_height above the support): an invalid estimate")
STATE_ODOM = Topic("/state/odom", "nav_msgs/msg/Odometry", "stream",
                   decimated("state_estimator", "odometry_period", 100), "estimated pelvis pose and twist")
GOAL_POSE = Topic("/goal_pose", "geometry_msgs/msg/PoseStamped", "status", "on demand",
                  "operator waypoint: goal pelvis pose, world frame")
FOOTSTEPS = Topic("/planner/footsteps", "thor_msgs/msg/FootstepPlan", "plans", "on (re)plan",
                  "footholds and step timing of a goal, or the rest of a walk answering a replan request (plan_id)")
DCM_TRAJECTORY = Topic("/planner/dcm_trajectory", "thor_msgs/msg/DCMTrajectory", "plans", "on (re)plan",
                       "time-varying DCM/VRP/CoP reference of the plan of the same plan_id")
PLANNER_STATUS = Topic("/planner/status", "thor_msgs/msg/BehaviorStatus", "latched", "on request",
                       "outcome of the last goal or replan: planned, or rejected with the reason (sensor_stamp: "
                       "the replan request's stamp)")
REPLAN_REQUEST = Topic("/planner/replan_request", "thor_msgs/msg/ReplanRequest", "status", "every heel strike",
                       "the rest of a walk again from the measured feet, DCM and CoM: at heel strike, after a "
                       "push moved the landing point, or to stop")
CONTACTS = Topic("/behavior/contacts", "thor_msgs/msg/ContactState", "latched", "on change",
                 "support phase and active contact points requested by the behaviour")
BEHAVIOR_STATUS = Topic("/behavior/status", "thor_msgs/msg/BehaviorStatus", "stream",
                        decimated("behavior", "step_period", 100),
                        "state machine state, last request outcome, walk progress (step i of n, distance left); "
                        "answers every state sample it steps (all in lockstep, once its replan is answered) with "
                        "its sensor_stamp, the reference revision and the contacts_stamp in force")
REFERENCES = Topic("/behavior/references", "thor_msgs/msg/TaskReferences", "latched", "on change",
                   "task references (contacts, DCM, pelvis, swing foot, upper body, hand targets) sampled by time")
HAND_TARGETS = tuple(
    Topic(f"/operator/hand_target/{side}", "geometry_msgs/msg/PoseStamped", "status", "on demand",
          f"{side} palm-site pose target (Sec. 6.4), frame_id world or pelvis; checked against the workspace, "
          "reached along a rate-limited minimum-jerk path; /behavior/set release_hands drops it")
    for side in ("left", "right"))
WBC_DIAG = Topic("/wbc/diagnostics", "thor_msgs/msg/ControllerDiagnostics", "stream",
                 decimated("wbc_controller", "diagnostics_period", 100),
                 "QP status, timing, admissible accelerations/forces, DCM/VRP/CoP")

SIM_BRIDGE = NodeInterface(
    name="sim_bridge",
    module="sim_bridge.node",
    summary="MuJoCo physics, emulated CAN bus and SEA drives; lockstep or real-time",
    publishes=(CLOCK, JOINT_STATES, IMU, FT_LEFT, FT_RIGHT, TRUTH_ODOM, TRUTH_COM, DRIVE_DIAG, DRIVE_STATE,
               PUSHES),
    subscribes=(JOINT_COMMAND, RUN_UNTIL),
    services=(
        Service("/sim/push", "thor_msgs/srv/Push", "apply a force for a duration at a point of a body"),
        Service("/sim/set_terrain", "thor_msgs/srv/SetTerrain", "choose the terrain"),
        Service("/sim/reset", "std_srvs/srv/Trigger", "reset to the standing keyframe"),
    ),
    ready_topic="/clock",
)

GRAVITY_COMP = NodeInterface(
    name="gravity_comp",
    module="thor_wbc.nodes.gravity_comp",
    summary="bring-up controller: fixed-base gravity compensation plus joint damping",
    publishes=(JOINT_COMMAND,),
    subscribes=(JOINT_STATES, IMU),
    ready_topic="/joint_command",
)

STATE_ESTIMATOR = NodeInterface(
    name="state_estimator",
    module="thor_wbc.nodes.state_estimator",
    summary="pelvis from leg kinematics over the contacts, AHRS orientation, kinematic Kalman filters (eqs. 28-30)",
    publishes=(ROBOT_STATE, STATE_ODOM),
    subscribes=(JOINT_STATES, IMU, FT_LEFT, FT_RIGHT, CONTACTS, WBC_DIAG, BEHAVIOR_STATUS),
    services=(Service("/state_estimator/reset", "std_srvs/srv/Trigger",
                      "forget latched contacts and filter states; re-initialise at the start pose (after /sim/reset)"),),
    ready_topic="/state/robot",
)

PLANNER = NodeInterface(
    name="planner",
    module="thor_wbc.nodes.planner",
    summary="footsteps from an operator goal and the time-varying DCM plan (Sec. 4.2)",
    publishes=(FOOTSTEPS, DCM_TRAJECTORY, PLANNER_STATUS),
    subscribes=(GOAL_POSE, ROBOT_STATE, REPLAN_REQUEST),
    services=(Service("/planner/replan", "std_srvs/srv/Trigger",
                      "replan the DCM from the measured state (start of each double support)"),
              Service("/planner/plan_goal", "thor_msgs/srv/PlanGoal",
                      "plan a goal with timing overrides and answer at once (accepted, or why not)")),
    ready_topic="/planner/status",
)

BEHAVIOR = NodeInterface(
    name="behavior",
    module="thor_wbc.nodes.behavior",
    summary="stand (Sec. 4.1: double/single support, capture steps) and walk (Sec. 4.2, Fig. 4: the planner's "
            "footsteps, heel strike from the sole F/T, toe-off, step adjustment) behaviours under one supervisor",
    publishes=(CONTACTS, REFERENCES, BEHAVIOR_STATUS, REPLAN_REQUEST),
    subscribes=(ROBOT_STATE, FOOTSTEPS, DCM_TRAJECTORY, PLANNER_STATUS, *HAND_TARGETS),
    services=(Service("/behavior/set", "thor_msgs/srv/SetBehavior",
                      "stand_double / stand_left / stand_right / walk / stop / safe / release_hands; rejected with a "
                      "reason when unsafe"),),
    ready_topic="/behavior/references",
)

WBC_CONTROLLER = NodeInterface(
    name="wbc_controller",
    module="thor_wbc.nodes.wbc_controller",
    summary="DCM tracking (eqs. 19-20), task PD laws (21-22), whole-body QP (12-18), notch (23), leaky integrator (24)",
    publishes=(JOINT_COMMAND, WBC_DIAG),
    subscribes=(ROBOT_STATE, REFERENCES, BEHAVIOR_STATUS, DCM_TRAJECTORY),
    ready_topic="/joint_command",
)

OPERATOR_TARGETS = Topic("/operator/targets", "geometry_msgs/msg/PoseArray", "latched", "on goal",
                         "the stance poses the active goal still walks to (WalkTo: one; FollowWaypoints: the rest); "
                         "empty when idle")

OPERATOR = NodeInterface(
    name="operator",
    module="thor_wbc.nodes.operator",
    summary="operator goals as ROS 2 actions (nav2's NavigateToPose / FollowWaypoints pattern): checked, planned "
            "by /planner/plan_goal, followed through the behaviour's status; cancel and preemption stop at the "
            "next landing",
    publishes=(OPERATOR_TARGETS,),
    subscribes=(BEHAVIOR_STATUS,),
    ready_topic="/operator/targets",
    actions=(Service("/walk_to", "thor_msgs/action/WalkTo",
                     "walk to a stance pose; feedback per step (state, step i of n, distance/yaw left, ETA); "
                     "result: outcome (reached, missed, rejected, canceled, preempted, failed), reason, pose error"),
             Service("/follow_waypoints", "thor_msgs/action/FollowWaypoints",
                     "walk through stance poses in order; result: which were reached and why not")),
)

NODES: dict[str, NodeInterface] = {n.name: n for n in (SIM_BRIDGE, GRAVITY_COMP, STATE_ESTIMATOR, PLANNER,
                                                       BEHAVIOR, WBC_CONTROLLER, OPERATOR)}
"""Every node of the stack by name (the runner's ``--nodes`` choices)."""


def topic(name: str) -> Topic | None:
    """The contract's row of topic ``name`` (None: not a topic of the stack)."""
    for node in NODES.values():
        for t in (*node.publishes, *node.subscribes):
            if t.name == name:
                return t
    return None
