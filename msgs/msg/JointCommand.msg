# Whole-body joint command sent to the drives (Sec. 5.1.1): torque and velocity setpoints per joint.
# Published by the whole-body controller, consumed by the sim_bridge / CAN host.

uint8 MODE_IMPEDANCE = 0   # eq. (26)/(27): tau* + k_q (q* - q) + damping toward qd*
uint8 MODE_DAMPING = 1     # safe mode: drives apply pure damping, setpoints ignored
uint8 MODE_DISABLED = 2    # drives off (zero current)

std_msgs/Header header                 # stamp: sim time the command was computed
builtin_interfaces/Time sensor_stamp   # stamp of the sensor sample this command answers (lockstep key)
uint8 mode                             # one of MODE_*
string[] joint_names                   # actuated joints in stack order (30)
float64[] effort                       # torque setpoints tau_a* after the notch filter (eq. 23) [Nm]
float64[] velocity                     # velocity setpoints qd_a* from the leaky integrator (eq. 24) [rad/s]
float64[] position                     # position setpoints q_a* [rad] (used only where stiffness > 0)
float64[] stiffness                    # joint stiffness k_q per joint [Nm/rad] (0 = position loop off)
float64[] damping                      # joint damping b_q per joint [Nm s/rad] (lower body: via b_l, eq. 27)
