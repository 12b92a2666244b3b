# Behaviour state machines (paper Sec. 4.1-4.2): stand in double and single support, walk (Fig. 4).
# Read by thor_wbc.behavior.BehaviorConfig via thor_wbc.params.load_params("behavior").
# SI units: m, s, N, rad. See docs/controller.md.
behavior:
  ros__parameters:
    com_height: 0.0                 # DCM/CoM height above the support [m]; 0 = keep the height measured at start
    weight_shift_duration: 1.5      # min-jerk DCM move between the support centre and the stance foot [s]
    settle_duration: 0.5            # wait after a DCM move before switching contacts [s]
    settle_timeout: 3.0             # DCM not within max_dcm_error this long after settling: abort the shift [s]
    stance_offset: [0.0, 0.0]       # DCM target on the stance sole, sole frame (x forward, y towards the body) [m]
    lift_duration: 1.0              # min-jerk swing foot lift to the hover pose [s]
    hover_height: 0.05              # swing-foot hover height above its ground pose [m]
    lower_duration: 1.0             # min-jerk lowering to the ground pose [s]
    touchdown_depth: 0.01           # lowering target below the ground pose, so the foot presses on [m]
    touchdown_force: 60.0           # sole F/T normal force that counts as touchdown [N] (~10 % of the weight)
    touchdown_min_fraction: 0.5     # touchdown is accepted only after this fraction of lower_duration
    touchdown_timeout: 1.5          # no touchdown this long after the planned touchdown: safe mode [s]
    late_touchdown_speed: 0.1       # no load when the swing target is reached: lower on at this peak speed [m/s]
    late_touchdown_depth: 0.05      # ... by at most this much more (then wait for the timeout) [m]
    max_dcm_error: 0.03             # |xi - xi_r| above this: support switches are rejected [m]
    invalid_estimate_ticks: 25      # consecutive invalid estimates before the behaviour goes safe
    recover_max_tilt: 0.2           # stand_double leaves safe mode only with the pelvis tilted at most this [rad]
    capture:                        # capture steps after a push (thor_wbc.behavior.capture, docs/controller.md)
      in_single_support: true       # step with the lifted foot when a push drives the DCM off the stance sole
      in_double_support: true       # forward/back from double support (never sideways: see docs/controller.md)
      trigger_margin_double: 0.0    # DCM this far outside the support polygon of both soles: step [m]
      trigger_margin_single: 0.02   # ... of the stance sole in single support [m]
      swing_duration: 0.35          # lift-off to the planned touchdown [s]
      step_height: 0.06             # first lift, straight up, above the higher of lift-off and touchdown [m]
      lift_fraction: 0.3            # that lift's share of swing_duration; then one min-jerk piece to touchdown
      com_drop: 0.06                # DCM height lowered during the step so the swing leg reaches [m]
      reach: 0.45                   # largest swing-sole distance from the stance sole centre [m]
      min_width: 0.18               # smallest lateral distance between the sole centres (no crossing) [m]
      vrp_margin_along: 0.04        # the free DCM's VRP is kept this far inside the stance sole's toe/heel [m]
      vrp_margin_across: 0.03       # ... and inner/outer edges [m]
      touchdown_fraction: 0.7       # touchdown accepted only after this fraction of swing_duration
      replan_window: 0.04           # the re-plan at the end of the lift averages the targets planned over this long before it [s]
      landing_offset: 0.05          # the swing sole lands this far beyond the predicted DCM, along its travel [m]
      max_steps: 6                  # capture steps in a row without standing settled: then safe mode (falling)
    hands:                          # operator hand targets (Sec. 6.4; thor_wbc.behavior.hands, /operator/hand_target/*)
      max_speed: 0.2                # peak palm speed on the way to a new target [m/s]
      max_angular_speed: 1.0        # peak palm angular speed [rad/s]
      min_duration: 0.5             # shortest move [s]
      workspace: [0.0, 0.75, -0.7, 0.7, -0.5, 0.6]   # accepted targets: x, y, z (min, max) from the pelvis, heading frame [m]
    walk:                           # the walk behaviour (Fig. 4; thor_wbc.behavior.walk, docs/walking.md)
      walk_on_plan: true            # a plan for a new goal (/goal_pose -> planner) starts the walk from standing
      touchdown_min_fraction: 0.5   # heel strike accepted only after this fraction of the single support
      swing_horizontal_fraction: 0.85  # the swing foot's horizontal move ends here; then it comes down over its target
      adjust_dcm_error: 0.04        # |xi - xi_r| in single support above this moves the landing point [m]
      adjust_gain: 1.0              # share of the predicted DCM offset at touchdown added to the landing point
      adjust_cop_forward: 0.08      # DCM error the stance sole's CoP takes back (sole half-length 0.125) [m]
      adjust_cop_lateral: 0.04      # ... sideways (sole half-width 0.0625): only the rest moves the landing [m]
      adjust_min_time_left: 0.15    # no adjustment when the swing lands in less than this [s]
      max_adjustment: 0.25          # largest move of a landing point from its plan [m]
      adjust_forward: 0.25          # a moved landing point at most this far ahead of the stance sole [m]
      adjust_backward: 0.10         # ... behind it [m]
      adjust_min_width: 0.15        # ... and between these beside it (the planner's step limits) [m]
      adjust_max_width: 0.30
      toe_off: true                 # reactive toe-off (Sec. 4.2) of the trailing foot in double support
      toe_off_min_fraction: 0.5     # ... not before this share of the double support (before, the trailing heel carries the weight)
      knee_soft_limit: 0.08         # trailing knee pitch below this (its limit is 0: straight) starts toe-off [rad]
      ankle_soft_limit: -0.31       # trailing ankle pitch below this (its limit -0.35) starts toe-off [rad]
      toe_pitch_limit: 0.35         # the pivoting foot is kept from pitching further than this [rad]
      ground_from_stance: true      # foothold height and swing sole tilt from the stance sole's plane, extended
      max_ground_tilt: 0.2          # ... tilted at most this much [rad] (11.5 deg)
