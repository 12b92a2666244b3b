# What the whole-body controller tracks (Sec. 4.1, Fig. 3), published by the behaviour node.
# Latched and sent only when it changes; the controller samples it by time at every tick.
# A trajectory is piecewise rest-to-rest minimum-jerk between waypoints (times absolute sim
# time [s], strictly increasing), held before the first and after the last waypoint.
# All positions and orientations are in the world frame.

std_msgs/Header header                    # stamp: sim time it was made; frame_id: "world"
uint32 revision                           # +1 for every new reference set
ContactState contacts                     # support phase and active contact points (QP contacts, eq. 11)
string dcm_mode                           # "hold": dcm_* below; "follow_plan": /planner/dcm_trajectory;
                                          # "free": dcm_* is the VRP the horizontal DCM runs free about
uint32 dcm_plan_id                        # follow_plan: the DCMTrajectory.plan_id followed (0: none)
float64[] dcm_times                       # DCM reference xi_r waypoints [s]
geometry_msgs/Point[] dcm_points          # [m]
float64[] pelvis_times                    # pelvis orientation waypoints (eq. 22, angular part) [s]
geometry_msgs/Quaternion[] pelvis_orientations   # pelvis orientation at each pelvis waypoint, world frame (unit quaternions)
string swing_side                         # "", "left" or "right": the lifted, tracked foot (eq. 22)
float64[] swing_times                     # swing-foot sole-centre position waypoints [s]
geometry_msgs/Point[] swing_positions     # [m]
geometry_msgs/Vector3[] swing_velocities  # velocity at each swing waypoint [m/s] (empty: at rest at every one;
                                          # else quintic Hermite pieces, zero acceleration at the waypoints)
float64[] swing_orientation_times         # swing-foot sole orientation waypoints [s]
geometry_msgs/Quaternion[] swing_orientations    # swing sole orientation at each swing waypoint, world frame (unit quaternions)
string[] joint_names                      # the upper-body joints referenced (eq. 21)
float64[] joint_times                     # [s]
float64[] joint_positions                 # len(joint_times) x len(joint_names), row-major [rad]
bool safe                                 # true: the controller sends MODE_DAMPING
string toe_off_side                       # "", "left", "right": that foot pivots about its toe contacts (Sec. 4.2)
float64 toe_pitch_limit                   # the pivoting foot is kept from pitching further than this [rad]
string[] hand_sides                       # hands tracked in Cartesian space at their palm sites (eq. 22, Sec. 6.4)
string[] hand_frames                      # per hand: "world", or "pelvis": relative to the pelvis heading frame
uint32[] hand_waypoints                   # waypoints per hand, in the order of hand_sides
float64[] hand_times                      # their times, hand after hand [s]
geometry_msgs/Point[] hand_positions      # palm-site positions [m]
geometry_msgs/Quaternion[] hand_orientations  # palm-site orientations
