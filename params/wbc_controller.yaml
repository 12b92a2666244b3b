# Whole-body QP of Sec. 3 (Eqs. 10-18). Weights: Table 2 of Hopkins et al. 2015 (diagonal of Q_b,
# i.e. the cost is sum_i w_i * e_i^2 in the task's units). Read by thor_wbc.wbc.WbcConfig /
# thor_wbc.wbc.defaults via thor_wbc.params.load_params("wbc_controller").
wbc_controller:
  ros__parameters:
    gravity: 9.81                       # m/s^2, w_g of Eq. (2)
    qp:
      backend: osqp                     # osqp (design) | daqp (exact dense active set)
      fallback: daqp                    # re-solves a tick whose answer fails the accuracy check ("" = none)
      weights:
        linear_momentum: [10.0, 10.0, 10.0]     # 1/N^2, Table 2 "l"
        angular_momentum: [1.0, 1.0, 1.0]       # 1/(Nm)^2, Table 2 "k"
        arms: 6.0                               # (s^2/rad)^2, Table 2 q_arms
        waist: 100.0                            # Table 2 q_waist
        neck: 6.0                               # not in Table 2: treated like the arms
        contact_points: 1.0e4                   # (s^2/m)^2, Table 2 r_contact points
        swing_foot_linear: [1000.0, 1000.0, 1000.0]   # Table 2 r_swing foot
        swing_foot_angular: [1000.0, 1000.0, 1000.0]  # Table 2 omega_swing foot
        pelvis_linear: [0.0, 0.0, 0.0]                # Table 2 has only the pelvis angular task
        pelvis_angular: [30.0, 30.0, 30.0]            # Table 2 omega_pelvis
      regularization:
        joint_acceleration: 1.0e-4      # lambda_qdd of Eq. (12), (s^2/rad)^2
        contact_force: 1.0e-4           # lambda_rho of Eq. (12), 1/N^2
      contact:
        friction_coefficient: 0.6       # mu of the friction pyramid, Eq. (11)
        normal: [0.0, 0.0, 1.0]         # world contact normal (flat ground)
      joint_limit_horizon: 0.15         # T of Eq. (14), s (paper: T ~ 0.15 s)
      osqp:                             # OSQP 1.x settings (see docs/wbc.md for how they were chosen)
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
