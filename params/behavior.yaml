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
