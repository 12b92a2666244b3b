# Footholds from an operator goal (Sec. 4.2), published by the planner.

std_msgs/Header header              # stamp: when planned (sim time); frame_id: "world"
builtin_interfaces/Time start_time  # sim time the first step starts
geometry_msgs/Pose goal             # goal pelvis pose the plan reaches, world frame
Footstep[] steps                    # in execution order; empty = stand still
