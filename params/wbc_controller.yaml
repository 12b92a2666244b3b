# Whole-body QP of Sec. 3 (Eqs. 10-18). Weights: Table 2 of Hopkins et al. 2015 (diagonal of Q_b,
# i.e. the cost is sum_i w_i * e_i^2 in the task's units). Read by thor_wbc.wbc.WbcConfig /
# thor_wbc.wbc.defaults via thor_wbc.params.load_params("wbc_controller").
wbc_controller:
  ros__parameters:
    gravity: 9.81                       # m/s^2, w_g of Eq. (2)
    qp:
      # daqp (exact dense dual active set, warm-started: 1 iteration a tick) | osqp (ADMM). On one
      # foot OSQP needed ~135 iterations and ended ~4 ticks/s "inaccurate" or at max_iter (docs/experiments/wbc.md)
      backend: daqp
      fallback: osqp                    # re-solves a tick whose answer fails the accuracy check ("" = none)
      weights:
        linear_momentum: [10.0, 10.0, 10.0]     # 1/N^2, Table 2 "l"
        angular_momentum: [1.0, 1.0, 1.0]       # 1/(Nm)^2, Table 2 "k"
        arms: 6.0                               # (s^2/rad)^2, Table 2 q_arms
        waist: 100.0                            # Table 2 q_waist
        neck: 6.0                               # not in Table 2: treated like the arms
        contact_points: 1.0e4                   # (s^2/m)^2, Table 2 r_contact points
        swing_foot_linear: [1000.0, 1000.0, 1000.0]   # Table 2 r_swing foot
        swing_foot_angular: [1000.0, 1000.0, 1000.0]  # Table 2 omega_swing foot
        # not in Table 2: a lifted foot whose reference is at rest (standing on one foot, not a
        # step) is weighted this much instead: soft across and up, so the QP may swing the free leg
        # out as a reaction mass against a push towards the stance side; firm along x, so it does not
        # swing it forward or back and delay a capture step (docs/controller.md); moving: Table 2
        swing_foot_hover_linear: [1000.0, 30.0, 30.0]
        swing_foot_hover_angular: [30.0, 30.0, 30.0]
        # not in Table 2: a hand with a Cartesian target (/operator/hand_target/*, Sec. 6.4 "large
        # weights to the upper body acceleration objectives" for aiming a hose); 0 when it has none
        hand_linear: [1000.0, 1000.0, 1000.0]
        hand_angular: [100.0, 100.0, 100.0]
        pelvis_linear: [0.0, 0.0, 0.0]                # Table 2 has only the pelvis angular task
        pelvis_angular: [30.0, 30.0, 30.0]            # Table 2 omega_pelvis
      regularization:
        joint_acceleration: 1.0e-4      # lambda_qdd of Eq. (12), (s^2/rad)^2
        contact_force: 1.0e-4           # lambda_rho of Eq. (12), 1/N^2
      contact:
        friction_coefficient: 0.6       # mu of the friction pyramid, Eq. (11)
        normal: [0.0, 0.0, 1.0]         # world contact normal (flat ground)
      joint_limit_horizon: 0.15         # T of Eq. (14), s (paper: T ~ 0.15 s)
      osqp:                             # OSQP 1.x settings (docs/experiments/wbc.md: how they were chosen)
        eps_abs: 1.0e-5
        eps_rel: 1.0e-5
        polishing: true
        polish_refine_iter: 3
        max_iter: 400                   # typical 20-65 warm; beyond this the fallback solves
        warm_starting: true
        adaptive_rho: true
        check_termination: 5
        scaling: 3                      # Ruiz iterations; 10 costs ~35 us per tick more, same accuracy
      daqp:                             # DAQP settings (exact solver)
        primal_tol: 1.0e-8
        iter_limit: 1000
      accuracy:                         # per-tick acceptance limits (else status INACCURATE)
        centroidal_force: 0.01          # N, Eq. (13) force rows
        centroidal_moment: 0.01         # Nm, Eq. (13) moment rows
        force_bound: 0.01               # N, violation of rho >= 0 (Eq. 16)
        torque_limit: 0.01              # Nm, violation of |tau| <= tau_max (Eq. 15)
        joint_limit: 0.01               # rad/s^2, violation of the Eq. (14) bounds
        dual_residual: 1.0e-5           # relative ||P x + q + G^T y||_inf (optimality)
        complementarity: 1.0e-5         # relative max |y_i| * distance to its bound (active set)
    # ---- whole-body controller core (thor_wbc.controller, docs/controller.md) ----
    dt: 0.002                           # control period [s] (sim_bridge control_rate_hz 500)
    contact_points:                     # QP contacts = sole corners moved inwards ("virtual toe and heel
      inset_along: 0.0                  # contacts", Sec. 6.1): CoP margin to the toe/heel edges [m]
      inset_across: 0.0                 # margin to the inner/outer edges [m] (0: the real corners; 0.02 m
                                        # along cost ~3 N s of push recovery on one foot)
    dcm_tracker:                        # Eq. (19)-(20), gains of Sec. 6
      # proportional k_xi [1/s] (horizontal, vertical). Paper: 2.5, 2.5, 7.5. Horizontal 6 here: when
      # the CoP saturates after a push, the larger VRP demand makes the QP trade more angular momentum
      # (hip/arm strategy, Sec. 6.1) for linear momentum; +5 N s single support (docs/experiments/controller.md)
      k_xi: [6.0, 6.0, 7.5]
      k_Xi: [0.75, 0.75, 0.75]          # integral k_Xi [1/s^2]
      integral_limit: [0.05, 0.05, 0.05]  # anti-windup |int(xi_r - xi) dt| [m s]
    pelvis:                             # Eq. (22) angular part, Table 2 omega_pelvis
      frame: pelvis
      kp: [70.0, 70.0, 30.0]            # K_R [1/s^2]
      ki: [50.0, 50.0, 30.0]            # integral [1/s^3]
      kd: [30.0, 30.0, 15.0]            # B_R [1/s]
      integral_limit: [0.05, 0.05, 0.05]  # |int(theta e) dt| [rad s]
    swing_foot:                         # Eq. (22), Table 2 r_swing foot / omega_swing foot
      frames: {left: l_sole_center, right: r_sole_center}
      kp_linear: [150.0, 150.0, 200.0]
      # integral [1/s^3]: Table 2 has 100; horizontally 400 (|int| up to 0.02 m s): the SEA legs'
      # stiction left the swing sole ~2 cm short of its foothold with 100 (docs/experiments/walking.md)
      ki_linear: [400.0, 400.0, 100.0]
      kd_linear: [20.0, 20.0, 20.0]
      # yaw stiffer than Table 2 (300 / 30, integral 400): with 100 / 20 / 100 the SEA legs landed
      # each sole 1-2 deg toed out and a turn 2-3.5 deg short, so a 1.2 s-step walk with a 45 deg
      # turn ended 4.5 deg off its heading (1.1 deg now; docs/experiments/walking.md)
      kp_angular: [100.0, 100.0, 300.0]
      ki_angular: [100.0, 100.0, 400.0]
      kd_angular: [10.0, 10.0, 30.0]
      integral_limit_linear: 0.02       # [m s]
      integral_limit_angular: 0.05      # [rad s]
    hands:                              # Eq. (22) at the palm sites for a hand with a Cartesian target (Sec. 6.4)
      frames: {left: l_hand, right: r_hand}
      kp_linear: [150.0, 150.0, 150.0]  # like the swing foot's
      ki_linear: [100.0, 100.0, 100.0]  # integral action takes out an unmodelled hand load (a hose)
      kd_linear: [25.0, 25.0, 25.0]
      kp_angular: [100.0, 100.0, 100.0]
      ki_angular: [50.0, 50.0, 50.0]
      kd_angular: [20.0, 20.0, 20.0]
      integral_limit_linear: 0.02       # [m s]
      integral_limit_angular: 0.05      # [rad s]
    joints:                             # Eq. (21) joint PD per task group, Table 2
      waist: {kp: 40.0, kd: 20.0}
      arms: {kp: 15.0, kd: 10.0}
      neck: {kp: 15.0, kd: 10.0}        # not in Table 2: like the arms
    output_filters:                     # Sec. 5.1.1
      torque_notch_hz: 20.0             # Eq. (23) omega_n / 2 pi on tau_a
      torque_notch_q: 10.0              # Eq. (23) Q
      leak_rate_lower_body: 75.0        # Eq. (24) alpha, SEA joints [1/s]
      leak_rate_upper_body: 0.0         # Eq. (24) alpha, stiff joints [1/s]
    command:                            # JointCommand fields besides effort/velocity
      # b_q sent per joint [Nm s/rad]. The SEA drives ignore it (they apply Eq. 27 with their own
      # b_l = 10000 N s/m, eta = 0.625, params/drives.yaml); the ideal drive path applies
      # b_q (qd* - qd). Values = the SEA drives' equivalent joint damping b_l r^2 (legs) and the
      # stiff drives' velocity gains (upper body), looked up like params/drives.yaml.
      damping: {hip_yaw: 8.0, hip_roll: 33.0, hip_pitch: 29.0, knee: 29.0, ankle: 33.0,
                waist: 40.0, shoulder: 20.0, elbow: 10.0, wrist: 2.0, neck: 1.0}
      stiffness: 0.0                    # k_q [Nm/rad]: position loop off (Sec. 5.1)
    fallback:                           # a tick whose QP is not OK (after the exact re-solve)
      hold_ticks: 10                    # repeat the last good command for at most this many ticks
      # then MODE_DAMPING (the drives' safe damping) until a tick solves again
