# Footstep and time-varying DCM planner (paper Sec. 4.2 and 6.2). Lengths m, angles rad, times s.
planner:
  ros__parameters:
    footsteps:
      step_duration: 3.5                 # total duration of one step (double + single support), Sec. 6.2
      double_support_fraction: 0.375     # share of the step in double support (1.3125 s of 3.5 s)
      final_double_support_duration: 1.3125  # CoP transfer to the centre of both feet after the last step
      swing_apex_height: 0.09            # swing foot apex above the higher of lift-off/landing height
      step_width: 0.20                   # nominal lateral distance between the sole centres
      min_step_width: 0.15               # lateral sole-centre distance limits (feet 0.125 m wide)
      max_step_width: 0.30
      max_step_length: 0.175             # forward offset of the landing foot w.r.t. the stance foot
                                         # (the paper's "stride length 0.175 m", read foot-to-foot)
      max_step_length_back: 0.10         # backward offset limit
      max_step_yaw: 0.35                 # |yaw(landing) - yaw(stance)| limit
      max_goal_distance: 5.0             # goals farther from the stance centre are rejected
      max_steps: 60                      # give up ("unreachable") beyond this many steps
      turn_then_walk_distance: 0.6       # goals farther than this: turn, walk straight, turn
      turn_in_place_min_angle: 0.2       # smaller heading errors are absorbed while walking
      first_swing_side: left             # when the motion does not prefer a side
      side_preference_distance: 0.02     # lateral motion / turning beyond these picks the leading foot
      side_preference_yaw: 0.05
      foot_length: 0.25                  # sole size (paper Sec. 6.1), foothold = sole centre
      foot_width: 0.125
      obstacle_margin: 0.03              # clearance between a sole and a keep-out region
      position_tolerance: 1.0e-4         # "already there" tolerances
      yaw_tolerance: 1.0e-3
    overrides:                           # accepted range of a WalkTo goal's timing overrides (0 = none)
      step_duration: [1.0, 5.0]          # [s] one step
      stride: [0.05, 0.25]               # [m] max_step_length
    dcm:
      dt: 0.005                          # planner time step (Sec. 4.2)
      horizon: 6.0                       # nominal plan length; the DCM rests on the VRP at its end
      settle_duration: 0.5               # hold on the final support after the final transfer
      gravity: 9.81
      com_height: 0.90                   # nominal CoM height above the supporting sole (Sec. 6.1)
      heel_toe_offset: 0.0               # single support CoP moves from -offset to +offset along the sole x-axis
      double_support_cop: ramp           # ramp: CoP moves linearly trailing -> leading foot; step: jumps at DS start
      mpc:
        preview: 0.5                     # preview window from the measured DCM (Sec. 4.2)
        dcm_weight: 0.1                  # weight on the DCM deviation from the nominal plan [1/m^2]
        vrp_weight: 1.0                  # weight on the VRP deviation from the nominal plan [1/m^2]
        vrp_rate_weight: 10.0            # weight on VRP deviation changes per step [1/m^2]
