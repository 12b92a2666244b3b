"""The THOR-like humanoid model: MJCF path and the names every other module refers to.

``thor.xml`` is read unchanged by MuJoCo (simulation) and by ``pinocchio.buildModelFromMJCF``
(:class:`thor_wbc.dynamics.model.RobotDynamics`); see ``docs/robot_model.md`` for the joint
table, masses and frames. All joint vectors in the stack use the order of :data:`JOINT_NAMES`,
which is also the order of the joints in the model tree and of the ``<motor>`` actuators.
"""
from __future__ import annotations

from pathlib import Path

MODEL_PATH: Path = Path(__file__).resolve().with_name("thor.xml")
"""The MJCF file (floating base at the pelvis, 30 hinges, 30 motors, keyframe ``stand``)."""

JOINT_NAMES: tuple[str, ...] = (
    # legs, driven by linear series elastic actuators (SEAs)
    "l_hip_yaw", "l_hip_roll", "l_hip_pitch", "l_knee_pitch", "l_ankle_pitch", "l_ankle_roll",
    "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee_pitch", "r_ankle_pitch", "r_ankle_roll",
    # waist, stiff rotary actuators (as the rest of the upper body)
    "waist_yaw", "waist_pitch",
    # arms
    "l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow_pitch",
    "l_wrist_yaw", "l_wrist_roll", "l_wrist_pitch",
    "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow_pitch",
    "r_wrist_yaw", "r_wrist_roll", "r_wrist_pitch",
    # neck
    "neck_yaw", "neck_pitch",
)

SEA_JOINTS: tuple[str, ...] = JOINT_NAMES[:12]
"""The series-elastic (leg) joints; the remaining 18 are stiff rotary joints."""

CONTACT_SITES: dict[str, tuple[str, str, str, str]] = {
    side: tuple(f"{s}_{corner}" for corner in ("toe_outer", "toe_inner", "heel_outer", "heel_inner"))
    for side, s in (("left", "l"), ("right", "r"))
}
"""The four bottom corners of each sole (order toe_outer, toe_inner, heel_outer, heel_inner)."""

SIDES: tuple[str, str] = ("left", "right")
"""The two feet (and hands), in the order every per-side vector uses."""

OTHER: dict[str, str] = {"left": "right", "right": "left"}
"""The opposite side."""

CONTACT_NAMES: tuple[str, ...] = CONTACT_SITES["left"] + CONTACT_SITES["right"]
"""The eight contact points of the 4-point foot model (Fig. 2), left foot first."""

UPPER_BODY_JOINTS: tuple[str, ...] = JOINT_NAMES[12:]
"""The 18 stiff upper-body joints (waist, arms, neck) whose references the behaviour sets."""

# ContactState.PHASE_* (thor_msgs), repeated here so the cores do not import ROS messages.
PHASE_DOUBLE_SUPPORT, PHASE_LEFT_SUPPORT, PHASE_RIGHT_SUPPORT, PHASE_FLIGHT = 0, 1, 2, 3


def support_phase(active) -> int:
    """``PHASE_*`` from an (8,) active mask over :data:`CONTACT_NAMES` (which feet touch)."""
    flags = active.tolist() if hasattr(active, "tolist") else list(active)  # plain bools: cheap
    left, right = any(flags[:4]), any(flags[4:])
    if left and right:
        return PHASE_DOUBLE_SUPPORT
    if left:
        return PHASE_LEFT_SUPPORT
    if right:
        return PHASE_RIGHT_SUPPORT
    return PHASE_FLIGHT

SOLE_SITES: dict[str, str] = {"left": "l_sole_center", "right": "r_sole_center"}
"""Centre of each sole's bottom face (on the floor when the foot is flat)."""

FT_SITES: dict[str, str] = {"left": "l_ft", "right": "r_ft"}
"""Ankle/sole interface where the six-axis force/torque sensors sit."""

FT_SENSORS: dict[str, tuple[str, str]] = {
    "left": ("l_ft_force", "l_ft_torque"),
    "right": ("r_ft_force", "r_ft_torque"),
}
"""MuJoCo sensor names (force, torque) at :data:`FT_SITES`, expressed in the site frame."""

HAND_SITES: dict[str, str] = {"left": "l_hand", "right": "r_hand"}
"""Palm sites where hand loads are applied (8 cm below the wrist pitch axis)."""

PELVIS: str = "pelvis"
"""The floating-base body (x forward, y left, z up)."""

IMU_SITE: str = "imu"
"""IMU site on the pelvis (at the pelvis origin, axes aligned with the pelvis)."""

IMU_SENSORS: dict[str, str] = {"quat": "imu_quat", "gyro": "imu_gyro", "accel": "imu_acc"}
"""MuJoCo sensor names at :data:`IMU_SITE` (framequat w,x,y,z; gyro rad/s; accelerometer m/s^2)."""

STAND_KEYFRAME: str = "stand"
"""Keyframe (MuJoCo) / reference configuration (pinocchio) of the nominal standing posture."""
