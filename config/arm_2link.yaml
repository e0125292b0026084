# arm_2link: a planar 2-link arm in a vertical plane (closed-form M, V, G; exact stick–slip
# per joint). θ₁ from the horizontal, θ₂ relative to link 1. config/models/arm_2link.xml is
# its MJCF twin (same masses and lengths) for cross-checks.
/**:
  ros__parameters:
    model: arm_2link
    joints: [joint1, joint2]
    sample_period: 0.001              # L (s)
    mass: [2.0, 1.0]                  # m₁, m₂ (kg)
    length: [0.5, 0.4]                # l₁, l₂ (m)
    mass_distribution: uniform        # point: masses at the link tips
    payload: 0.0                      # point mass at the tip of link 2 (kg), run-time
    gravity: 9.80665                  # g (m/s²)
    viscous_friction: [1.0, 0.5]      # c per joint (N·m·s/rad)
    coulomb_friction: [1.0, 0.5]      # F_c per joint (N·m)
    static_friction: [-1.0, -1.0]     # F_s per joint (N·m); negative: equal to F_c
    substeps: 10                      # integrator sub-steps per control period
    initial_position: [0.3, 0.4]      # rad: θ_d(0) of tdcim_arm_2link.yaml
