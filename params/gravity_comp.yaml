# gravity_comp: bring-up controller, fixed-base gravity compensation + joint damping
# (src/thor_wbc/control/gravity_comp.py). Gains by joint group.
gravity_comp:
  ros__parameters:
    damping:                  # [Nm s/rad] b_q toward zero velocity (applied by the drives)
      legs: 5.0
      waist: 5.0
      arms: 1.0
      neck: 0.2
    stiffness:                # [Nm/rad] k_q toward the first sample's pose (0 = pure gravity comp)
      legs: 0.0
      waist: 0.0
      arms: 0.0
      neck: 0.0
