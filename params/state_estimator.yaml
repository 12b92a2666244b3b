# State estimator (paper Sec. 5.2, eqs. 28-30). SI units: m, s, rad, N. See docs/state_estimation.md.
state_estimator:
  ros__parameters:
    dt: 0.002                       # sensor sample period = Kalman Delta T (sim_bridge control_rate_hz 500)
    gravity: 9.81                   # g for omega = sqrt(g / (z_com - z_support))
    omega: 0.0                      # fixed DCM natural frequency [1/s]; 0 = from the CoM height
    min_com_height: 0.2             # z_com - z_support below this: estimate invalid (robot down)
    initial_pelvis_xy: [0.0, 0.0]   # pelvis x, y at start (world)
    initial_ground_height: 0.0      # z of the lowest sole corner at start
    joint_velocity_source: message  # message: JointState.velocity (encoder backward differences);
                                    # differentiate: backward difference of JointState.position here
    contact_force_threshold: 30.0   # sole normal force [N] for a foot to count as loaded (~5 % of weight)
    gate_contacts_by_force: true    # requested contacts are used only while their foot is loaded
    input_timeout: 0.01             # QP accelerations older than this are ignored (u = 0) [s]
    imu_frozen_samples: 10          # IMU bit-identical this many samples: frozen, estimate invalid (0: off)
    encoders_frozen_samples: 10     # every encoder bit-identical this many samples: frozen, invalid (0: off)
    sync_queue: 20                  # incomplete sensor stamps kept while waiting for the rest
    world_frame: world              # header.frame_id of /state/robot and /state/odom
    base_frame: pelvis              # child_frame_id of /state/odom
    kalman:                         # eq. (30) variances: Q per step [(m/s)^2, (rad/s)^2], R of the measurement
      base_linear:                  # measurement: -(J_c qdot) averaged over the contacts
        process_noise: 2.0e-5       # ~ (2 m/s^2 acceleration error * dt)^2
        measurement_noise: 4.0e-4   # ~ (0.02 m/s)^2
      base_angular:                 # measurement: gyro
        process_noise: 1.0e-4
        measurement_noise: 1.0e-4
      leg_joints:                   # measurement: encoder derivatives
        process_noise: 1.0e-4       # ~ (5 rad/s^2 * dt)^2
        measurement_noise: 4.0e-4   # ~ (0.02 rad/s)^2
      upper_body_joints:
        process_noise: 1.0e-4
        measurement_noise: 4.0e-4
