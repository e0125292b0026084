# arm6: the 6-DOF small industrial arm of config/models/arm6.xml (≈ 5 kg payload class),
# simulated by MuJoCo. mujoco.model is resolved against the package's config/ directory.
# MuJoCo's timestep (0.5 ms in the model) sub-steps the 1 ms control period.
/**:
  ros__parameters:
    model: mujoco
    mujoco.model: models/arm6.xml
    joints: [joint1, joint2, joint3, joint4, joint5, joint6]
    sample_period: 0.001              # L (s): a whole number of MuJoCo timesteps
    mujoco.payload_body: payload      # the tool/payload body at the flange
    mujoco.payload_mass: 1.0          # kg (changeable at run time, e.g. 5.0)
    initial_position: [0.0, 0.2, 0.3, 0.0, -0.8, 0.0]   # rad: θ_d(0) of tdcim_arm6.yaml
