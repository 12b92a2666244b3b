# Behaviour state machine (paper Sec. 4.1-4.2): the stand behaviour in double and single support.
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
    touchdown_timeout: 1.5          # no touchdown this long after the lowering ended: safe mode [s]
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
