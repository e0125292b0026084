# The 1-DOF manipulator of paper 000, section 4 (Fig. 6): a point mass m = 1 kg at the tip of
# a massless link l = 1 m, θ from the horizontal (gravity torque m·g·l·cos θ), viscous
# friction 5 N·m/(rad/s), Coulomb friction 5 N·m; the paper gives no stiction level, so the
# static (breakaway) level equals the Coulomb one (static_friction < 0 means "equal").
/**:
  ros__parameters:
    model: arm_1dof
    joints: [joint1]
    sample_period: 0.001       # L = 1 ms (s)
    mass: 1.0                  # m (kg)
    length: 1.0                # l (m)
    gravity: 9.80665           # g (m/s²)
    viscous_friction: 5.0      # c (N·m·s/rad)
    coulomb_friction: 5.0      # F_c (N·m)
    static_friction: -1.0      # F_s (N·m); negative: equal to F_c
    substeps: 100              # integrator sub-steps per control period
    initial_position: 0.0      # θ(0) (rad) = θ_d(0) of eq. (33); tdc sim starts here too
