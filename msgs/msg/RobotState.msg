# Estimated floating-base and joint state (Sec. 5.2, eqs. 28-30), published by the state estimator.
# Everything here is an estimate from sensors only: never ground truth.

std_msgs/Header header                   # stamp: sim time of the sensor sample; frame_id: "world"
builtin_interfaces/Time sensor_stamp     # stamp of the newest sensor message used (for latency)
geometry_msgs/Pose pelvis_pose           # pelvis (floating-base) frame in world [m, unit quaternion]
geometry_msgs/Twist pelvis_twist         # pelvis velocity, world-aligned axes at the pelvis origin [m/s, rad/s]
string[] joint_names                     # the 30 actuated joints in thor_wbc.robot.JOINT_NAMES order ("stack order", listed in docs/messages.md)
float64[] position                       # joint positions q, one per joint_names entry [rad]
float64[] velocity                       # filtered joint velocities (Kalman, eq. 29) [rad/s]
geometry_msgs/Point com                  # centre of mass x, world frame [m]
geometry_msgs/Vector3 com_velocity       # CoM velocity, world frame [m/s]
geometry_msgs/Point dcm                  # time-varying DCM xi = x + xdot/omega (eq. 4), world frame [m]
float64 omega                            # DCM natural frequency omega used for dcm [1/s]
geometry_msgs/Vector3 linear_momentum    # l, world frame [kg m/s]
geometry_msgs/Vector3 angular_momentum   # k about the CoM, world frame [kg m^2/s]
float64 support_height                   # z of the active support (mean of the active contact points) [m]
float64[] foot_normal_force              # [left, right] sole normal force: +z of each F/T frame, the ground pushing on the foot (positive when loaded); two entries, the behaviour detects touchdown from them (a message with another count leaves its last values) [N]
ContactState contacts                    # contacts assumed by the estimator (latched positions)
