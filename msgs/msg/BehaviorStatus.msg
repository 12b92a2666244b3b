# State of the behaviour state machine (Sec. 4.1-4.2, Fig. 4), published by the behaviour node.

std_msgs/Header header                 # stamp: sim time
builtin_interfaces/Time sensor_stamp   # the state sample this status answers (lockstep key of the controller)
uint32 reference_revision              # TaskReferences.revision in force after this sample
string behavior               # active behaviour, e.g. "stand", "step"
string state                  # state inside it, e.g. "double_support", "single_support_left", "safe"
float64 time_in_state         # [s] since the state was entered
bool ok                       # false when the behaviour has faulted into a safe mode
string message                # human-readable detail: last transition, last rejected request and why
uint32 step_index             # walking: the step being taken (1-based; 0: not walking)
uint32 step_count             # walking: steps in the walk (taken + left)
float64 distance_left         # walking: stance centre to goal [m]
float64 yaw_left              # walking: heading to goal [rad]
uint32 plan_id                # walking: the plan followed
builtin_interfaces/Time contacts_stamp   # header.stamp of the /behavior/contacts in force after this sample (the estimator's lockstep key)
