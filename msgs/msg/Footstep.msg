# One planned foothold and the timing of the step that reaches it (Sec. 4.2).

uint8 SIDE_LEFT = 0
uint8 SIDE_RIGHT = 1

uint8 side                        # which foot lands here: SIDE_*
geometry_msgs/Pose pose           # sole-centre pose at touchdown, world frame [m, unit quaternion]
float64 step_duration             # total step time: double + single support [s]
float64 double_support_fraction   # fraction of step_duration in double support before lift-off [-]
float64 swing_apex                # swing-foot apex height above the higher of lift-off/touchdown [m]
