# Footholds from an operator goal (Sec. 4.2), or the rest of a walk replanned at a heel strike or
# after a push (answering a ReplanRequest), published by the planner.

std_msgs/Header header                 # stamp: when planned (sim time); frame_id: "world"
uint32 plan_id                         # increases with every plan; DCMTrajectory.plan_id of its DCM reference
uint32 goal_id                         # the goal walked to (a replan keeps its plan's)
uint32 steps_done                      # steps of this goal's walk that landed before steps[0]
bool replan                            # true: answers the ReplanRequest of request_stamp
builtin_interfaces/Time request_stamp  # that request's header.stamp
builtin_interfaces/Time start_time     # sim time the first step starts
geometry_msgs/Pose goal                # goal stance-centre pose the plan reaches, world frame
geometry_msgs/Pose left_start          # sole-centre poses the plan starts from
geometry_msgs/Pose right_start         # as left_start, right sole
float64 final_double_support_duration  # transfer to the centre of both feet after the last step [s]
Footstep[] steps                       # in execution order; empty = stand still
