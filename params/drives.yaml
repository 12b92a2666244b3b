# Drive-side models (series-elastic leg actuators, stiff upper-body drives) and the
# emulated CAN protocol, read by the simulator bridge (thor_wbc.drives, thor_wbc.canbus).
# See docs/drives.md and docs/can_protocol.md. Units are in the key suffixes.
sim_bridge:
  ros__parameters:
    drives:
      rate_hz: 2000.0              # drive-side loop rate (paper Sec. 5.1: 2 kHz)
      model: sea                   # sea: SEA plants + force loops; ideal: tau = sat(tau_cmd)
      seed: 0                      # force-sensor noise seed
      sea:                         # Table 1 + assumptions (marked *)
        ball_screw_pitch_m: 0.002
        pulley_ratio: 3.0
        torque_constant_NmpA: 0.0255
        screw_efficiency: 0.9      # * ball-screw efficiency -> gamma = 216 N/A
        spring_stiffness_Npm: 655000.0
        sprung_mass_kg: 100.0      # * lumped m_L (reflected rotor ~1e-6 kg m^2 + screw + housing)
        transmission_damping_Nspm: 1500.0   # * b_L (open-loop zeta ~ 0.09)
        stiction_N: 200.0          # paper Sec. 5.1.2: ~200 N stiction
        coulomb_N: 150.0           # * sliding friction
        stribeck_velocity_mps: 0.005        # *
        max_velocity_mps: 0.2
        stall_force_N: 4450.0      # * force-speed line: full peak force up to 0.1 m/s
        peak_force_N: 2225.0
        continuous_force_N: 640.0
        thermal_time_constant_s: 60.0       # * I^2t derating to the continuous current
        force_noise_N: 1.0         # * spring-deflection sensor noise (std)
      sysid:                       # fixed-fixture identification (thor_wbc.drives.sysid)
        duration_s: 20.0
        rms_current_A: 4.0
        bias_current_A: 0.0
        band_hz: [1.0, 150.0]
        seed: 1
      nominal_plant:               # P_n of Eq. (25) identified by `scripts/bench.py drive`
        dc_gain_NpA: 215.66
        stiffness_Npm: 655000.0
        mass_kg: 100.83
        damping_Nspm: 3838.0
      force_control:               # Fig. 5 inner loop (A per N of force error)
        kp_ApN: 0.0128
        ki_ApNs: 0.3
        kd_AspN: 0.00014
        derivative_filter_hz: 100.0   # 200 Hz let the current chatter at the 2 kHz Nyquist (stick-slip):
                                      # RMS 512 N-equivalent for a 300 N mean, I2t derating within ~12 s of walking
        dob:
          enabled: true
          q_filter_hz: 30.0        # Q_d break frequency (paper: 30 Hz)
          q_filter_zeta: 0.707
        current_notch:             # Q_n form of Eq. (23) on the motor current
          f_hz: 300.0
          Q: 2.0
      impedance:                   # Eqs. (26)-(27)
        mode: actuator_damping     # actuator_damping: Eq. (27); joint_damping: Eq. (26)
        k_q_Nmprad: 0.0
        b_q_Nmsprad: 0.0           # Eq. (26) joint damping
        b_l_Nspm: 10000.0          # Eq. (27) actuator damping
        eta: 0.625
      mechanisms:                  # left leg; the right leg mirrors y. docs/drives.md
        # hip_yaw_roll: Rot(z, q_yaw) Rot(x, q_roll); arms 0.020 (yaw) / 0.070 m (roll): lateral
        # lever 72.8 mm, SEAs inclined 15.9 deg. The roll arm is sized for one-leg stance: the stance
        # hip roll holds ~66 Nm, i.e. ~540 N per SEA (< 640 N continuous). docs/drives.md
        hip_yaw_roll:
          axes: [0.0, 0.0, 1.0, 1.0, 0.0, 0.0]
          moving_points_m: [0.03, 0.0728011, 0.0, -0.03, 0.0728011, 0.0]
          base_points_m: [0.0986803, 0.0728011, 0.240381, -0.0986803, 0.0728011, 0.240381]
        ankle_pitch_roll:          # Rot(y, q_pitch) Rot(x, q_roll); arms 0.0405 / 0.0405 m
          axes: [0.0, 1.0, 0.0, 1.0, 0.0, 0.0]
          moving_points_m: [-0.0405, 0.0405, 0.0, -0.0405, -0.0405, 0.0]
          base_points_m: [-0.0405, 0.0405, 0.30, -0.0405, -0.0405, 0.30]
        hip_pitch_moment_arm_m: 0.054     # Hoeken linkage, constant effective arm
        knee_pitch_moment_arm_m: 0.054
      # Per-joint values are looked up by the joint name without its l_/r_ prefix, first
      # as a whole (hip_yaw) and then by its first word (shoulder).
      # Parallel joints: 2 x 2225 N x arm (hip yaw 89, hip roll 311, ankle 180 Nm).
      torque_limits_Nm: {hip_yaw: 89.0, hip_roll: 311.0, hip_pitch: 120.0, knee: 120.0,
                         ankle: 180.0, waist: 150.0, shoulder: 80.0, elbow: 60.0,
                         wrist: 20.0, neck: 10.0}
      velocity_gains_Nmsprad: {waist: 40.0, shoulder: 20.0, elbow: 10.0, wrist: 2.0, neck: 1.0}
      safe_damping_Nmsprad: {hip: 15.0, knee: 15.0, ankle: 5.0, waist: 20.0, shoulder: 5.0,
                             elbow: 3.0, wrist: 0.5, neck: 0.3}
    can:
      bitrate_bps: 1000000         # classic CAN 2.0A, 11-bit identifiers
      control_rate_hz: 500.0       # host setpoint rate (one setpoint frame per drive per period)
      torque_feedback_divider: 4   # FEEDBACK_TORQUE sent every N-th setpoint (state every one)
      heartbeat_hz: 10.0           # host and drive heartbeats
      command_timeout_s: 0.02      # no setpoint for this long -> safe damping + fault frame
      heartbeat_timeout_s: 0.3     # no host heartbeat for this long -> safe damping + fault
      drive_response_delay_s: 0.00005  # drive processing time before its feedback frames
      scaling:
        torque_Nm_per_lsb: 0.01
        velocity_radps_per_lsb: 0.001
        position_rad_per_lsb: 0.0001        # int16 feedback position
        position_setpoint_rad_per_lsb: 0.000001  # int32 position setpoints
      # Dual-axis drives by name: node id (1..31, lower = higher priority), bus index, axes
      # (joint names; "" = unused axis). Legs first so their frames win arbitration.
      # limp_on_loss: the robot stands without it (arms, neck): its loss leaves it alone limp.
      drives:
        l_hip: {node: 1,  bus: 0, axes: [l_hip_yaw, l_hip_roll]}
        l_thigh: {node: 2,  bus: 0, axes: [l_hip_pitch, l_knee_pitch]}
        l_ankle: {node: 3,  bus: 0, axes: [l_ankle_pitch, l_ankle_roll]}
        r_hip: {node: 4,  bus: 1, axes: [r_hip_yaw, r_hip_roll]}
        r_thigh: {node: 5,  bus: 1, axes: [r_hip_pitch, r_knee_pitch]}
        r_ankle: {node: 6,  bus: 1, axes: [r_ankle_pitch, r_ankle_roll]}
        waist: {node: 7,  bus: 4, axes: [waist_yaw, waist_pitch]}
        l_shoulder: {node: 8,  bus: 2, axes: [l_shoulder_pitch, l_shoulder_roll], limp_on_loss: true}
        l_upper_arm: {node: 9,  bus: 2, axes: [l_shoulder_yaw, l_elbow_pitch], limp_on_loss: true}
        l_wrist: {node: 10, bus: 2, axes: [l_wrist_yaw, l_wrist_roll], limp_on_loss: true}
        l_hand: {node: 11, bus: 5, axes: [l_wrist_pitch, ""], limp_on_loss: true}
        r_shoulder: {node: 12, bus: 3, axes: [r_shoulder_pitch, r_shoulder_roll], limp_on_loss: true}
        r_upper_arm: {node: 13, bus: 3, axes: [r_shoulder_yaw, r_elbow_pitch], limp_on_loss: true}
        r_wrist: {node: 14, bus: 3, axes: [r_wrist_yaw, r_wrist_roll], limp_on_loss: true}
        r_hand: {node: 15, bus: 5, axes: [r_wrist_pitch, ""], limp_on_loss: true}
        neck: {node: 16, bus: 4, axes: [neck_yaw, neck_pitch], limp_on_loss: true}