# The behaviour asks the planner for the rest of a walk again (Sec. 4.2, "updated at the onset of each
# step"): at every heel strike from the actual foothold, after a push that moved the landing point, or to
# stop. Answered by a FootstepPlan (replan true, request_stamp = this stamp) and its DCMTrajectory.

std_msgs/Header header            # stamp: the state sample it was made from = the new plan's start time
uint32 plan_id                    # the plan being followed
uint32 next_step                  # index in that plan of the first step that has not landed
float64 swing_time_left           # > 0: step next_step is in the air and lands this long after the stamp [s]
bool target_moved                 # the landing pose of step next_step is `target` (step adjustment)
geometry_msgs/Pose target         # sole-centre landing pose when target_moved
bool stop                         # end the walk: the step in the air (if any), then a square-up step
geometry_msgs/Pose left_foot      # measured sole-centre poses (a swing foot: where it is now) [m]
geometry_msgs/Pose right_foot     # as left_foot, right sole [m]
geometry_msgs/Point dcm           # measured DCM [m]
geometry_msgs/Point com           # measured CoM [m]
