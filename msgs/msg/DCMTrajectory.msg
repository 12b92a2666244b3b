# Time-varying DCM reference (Sec. 2.3, 4.2; eqs. 4-9) sampled at a fixed step, published by the planner.
# All arrays have the same length N; sample i is at time t0 + i*dt. Vectors are in the world frame.

std_msgs/Header header                     # stamp: when planned (sim time); frame_id: "world"
uint32 plan_id                             # the plan (FootstepPlan.plan_id) this reference belongs to
builtin_interfaces/Time t0                 # sim time of sample 0
float64 dt                                 # sample period [s]
geometry_msgs/Point[] dcm                  # reference DCM xi_r [m]
geometry_msgs/Vector3[] dcm_velocity       # reference DCM rate xi_r_dot [m/s]
geometry_msgs/Point[] vrp                  # reference VRP r_vrp (eq. 8) [m]
geometry_msgs/Point[] cop                  # nominal CoP = eCMP (zero angular momentum) [m]
geometry_msgs/Point[] com                  # CoM from integrating eq. (5) forward [m]
float64[] omega                            # omega(t) [1/s]
float64[] omega_dot                        # d omega / dt [1/s^2]
uint8[] phase                              # ContactState.PHASE_* at each sample
