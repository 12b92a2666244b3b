# Active support contacts of the whole-body controller (the 4-corner foot model, Fig. 2).
# Published by the behaviour node (requested set) and echoed inside RobotState (estimated set).

uint8 PHASE_DOUBLE_SUPPORT = 0
uint8 PHASE_LEFT_SUPPORT = 1     # standing on the left foot, right foot swinging
uint8 PHASE_RIGHT_SUPPORT = 2    # standing on the right foot, left foot swinging
uint8 PHASE_FLIGHT = 3           # no contact (fault / lifted robot)

std_msgs/Header header           # stamp: sim time; frame_id: "world"
uint8 phase                      # one of PHASE_*
string[] names                   # the 8 sole-corner sites in thor_wbc.robot.CONTACT_NAMES order (listed in docs/messages.md); other names or another order are rejected
bool[] active                    # same length as names: used as a QP contact this tick
geometry_msgs/Point[] positions  # same length, world frame (the behaviour copies those of the last state estimate); an active point's position is latched when it becomes active and kept while it stays active, an inactive one is its current kinematic position [m]
float64 friction_coefficient     # Coulomb mu of the friction pyramid (eq. 11); an estimator echoes the value of the /behavior/contacts in force [-]
