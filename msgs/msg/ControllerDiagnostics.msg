# Per-tick diagnostics of the whole-body controller (Sec. 3, 4.1), published with every JointCommand.

uint8 STATUS_OK = 0
uint8 STATUS_INACCURATE = 1   # solver result failed the accuracy check: fallback used
uint8 STATUS_INFEASIBLE = 2
uint8 STATUS_FAILED = 3

std_msgs/Header header                    # stamp: sim time of the tick
builtin_interfaces/Time sensor_stamp      # sensor sample the tick answered
uint8 status                              # STATUS_*
string status_text                        # solver's own status and the fallback taken, if any
uint32 fallback_count                     # ticks that used a fallback since start
float64 solve_time                        # QP assembly + solve wall time [s]
uint32 iterations                         # solver iterations
float64 equality_residual                 # max |eq. 13 residual| [N or Nm]
geometry_msgs/Point dcm                   # measured DCM [m]
geometry_msgs/Point dcm_reference         # xi_r [m]
geometry_msgs/Point vrp_command           # VRP from the DCM law (eq. 19) [m]
geometry_msgs/Point cop_admissible        # CoP of the optimised contact forces [m]
geometry_msgs/Vector3 momentum_rate_desired   # l_dot_d (eq. 20) [N]
float64[] qdd_admissible                  # admissible accelerations q_dd_a, base then joints [m/s^2, rad/s^2]
float64[] tau_admissible                  # torques from eq. (18) before the notch [Nm]
string[] contact_names                    # active contact points
geometry_msgs/Vector3[] contact_forces    # optimised f_c = beta_c rho_c, world frame [N]
