# Operator node: the WalkTo and FollowWaypoints actions (issue 19). Lengths m, angles deg, times s.
operator:
  ros__parameters:
    distance_tolerance: 0.05      # a walk "reached" its target: stance centre within this
    yaw_tolerance_deg: 3.0        # ... and heading within this
    start_timeout: 2.0            # sim time for the behaviour to start walking an accepted plan
    settle_timeout: 300.0         # wall time to wait for a preempted walk to stop (lockstep may be slow)
    service_timeout: 5.0          # wall time for the planner's and the behaviour's answers
    status_timeout: 10.0          # wall time without /behavior/status before a walk is failed
    feedback_period: 0.5          # wall time between feedback messages (also on every step and state change)
