# sim_bridge: MuJoCo simulation, sensors, terrain and the drive path (docs/sim_bridge.md).
# Drive-model and CAN parameters live in params/drives.yaml (same `sim_bridge:` section).
sim_bridge:
  ros__parameters:
    mode: lockstep            # lockstep | realtime
    control_rate_hz: 500.0    # control period = 4 physics steps of 0.5 ms
    drive_mode: ideal         # ideal | sea (CAN bus + SEA drive models at the physics rate)
    drive_params_file: ""     # drive/CAN params when not given via --params-file ("" = params/drives.yaml)
    sea_transport: can        # sea only: can (host -> virtual CAN bus -> drive endpoint) | direct
    can_feedback_timeout: 0.02   # [s] host: a drive silent this long -> all drives latched in damping
    seed: 0                   # sensor-noise generator seed
    fixed_base: false         # pelvis welded to the world (hanging robot)
    fixed_base_height: 1.3    # [m] pelvis height when fixed_base (feet ~0.3 m above the floor)
    safe_damping: 10.0        # [Nm s/rad] b of the safe mode tau = -b qd
    command_timeout: 0.05     # [s] realtime: older newest command -> safe damping
    diagnostics_period: 0.1   # [s] sim time between /drives/diagnostics messages
    clock_period: 0.0         # [s] sim time between /clock messages; 0: every sample (real time: 0.01, runner)
    ground_truth_period: 0.0  # [s] same for /ground_truth/* (evaluation only; real time: 0.01, runner)
    lockstep:
      wait_warn_after: 2.0            # [s wall] warn (throttled) when waiting that long for a command
      initial_republish_period: 0.2   # [s wall] republish the first sample until a command arrives (also realtime)
      gated: false                    # step only up to /sim/run_until (scripts/demo.py sets it: reproducible runs)
      republish_after: 2.0            # [s wall] waiting that long: publish the awaited sample again (a swapped node)
    realtime:
      max_catchup_periods: 5  # control periods stepped per timer tick at most when behind
      time_scale: 1.0         # sim s per wall s, (0, 1]: < 1 runs real time slowed for a slow machine
    terrain:
      name: flat              # flat | slope | compliant | debris | block | low_friction | incline | balance_board | loose
      parameter: 0.0          # slope/incline [deg], stiffness [N/m], debris or block height [m], friction [-],
                              # board pivot depth [m], loose piece stiffness [N/m]
      friction: 0.0           # mu of the floor and every terrain geom, any terrain (0: the model's, 1)
      direction: 0.0          # incline: uphill towards [deg] (0: ahead +x, 180: downhill, 90: rising to the left)
      seed: 1                 # debris layout, loose piece heights
      limits:                 # accepted parameter range per terrain (requests outside: rejected)
        slope: [-20.0, 20.0]
        compliant: [2000.0, 10000000.0]
        debris: [0.002, 0.08]
        block: [0.005, 0.08]
        low_friction: [0.02, 2.0]
        incline: [-15.0, 15.0]
        balance_board: [0.0, 0.3]
        loose: [1000.0, 1000000.0]
        friction: [0.05, 2.0]
      slope:
        start_x: 0.6          # [m] ramp starts ahead of the robot
        length: 3.0           # [m] along the incline
        thickness: 0.2        # [m]
        half_width: 2.0       # [m]
        plateau_length: 20.0  # [m] flat part after an uphill ramp / before a downhill one
      compliant:
        damping_ratio: 1.0    # MuJoCo solref dampratio of the soft ground
      debris:
        count: 40
        region: [0.4, 3.0, -0.6, 0.6]   # x_min, x_max, y_min, y_max [m]
        half_size: [0.02, 0.06]         # [m] min, max half extent of a box in x and y
      block:                            # one box: the second foothold of a straight walk stands on it
        center: [0.375, -0.10]          # [m] x, y of its centre (under the right sole's 2nd landing, x 0.358)
        half_size: [0.175, 0.10]        # [m] half extent in x and y (the sole: 0.125 x 0.0625)
      balance_board:                    # a board under both feet on a hinge `parameter` below its top
        axis: x                         # x: it rolls (one foot rises as the other sinks) | y: it pitches
        tilt_limit: 10.0                # [deg] either way
        half_size: [0.3, 0.35]          # [m] x, y
        thickness: 0.03                 # [m]
        mass: 5.0                       # [kg]
        damping: 2.0                    # [N m s/rad] hinge
      loose:                            # sliding pieces sprung to their rest places (gravel-like)
        region: [0.3, 2.3, -0.35, 0.35] # [m] x_min, x_max, y_min, y_max
        piece_size: 0.1                 # [m] square pieces
        max_shift: 0.02                 # [m] either way in x and y
        damping: 50.0                   # [N s/m]
        piece_mass: 0.3                 # [kg]
        height_jitter: 0.01             # [m] rest heights of the tops, uniform in 0..this
    hand_load:
      left: 0.0               # [kg] mass added at site l_hand (built at start / reset)
      right: 0.0
      max: 20.0               # [kg] largest accepted load
    push:
      max_force: 2000.0       # [N]
      max_duration: 2.0       # [s]
      max_offset: 1.0         # [m] application point distance from the body origin
    sensors:
      encoder_bits: 18        # absolute joint encoders: resolution 2 pi / 2^bits
      encoder_noise: 0.0      # [rad] std dev
      velocity_noise: 0.0     # [rad/s] std dev on top of the encoder differences
      torque_noise: 0.1       # [Nm] std dev (load cells)
      imu_orientation_noise: 0.001   # [rad] std dev of a random rotation
      imu_gyro_noise: 0.005          # [rad/s]
      imu_accel_noise: 0.05          # [m/s^2]
      ft_force_noise: 0.5            # [N]
      ft_torque_noise: 0.02          # [Nm]
