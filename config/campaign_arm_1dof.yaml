# A robustness campaign of TDCIM (config/tdcim.yaml) on the 1-DOF arm of paper 000
# (config/arm_1dof.yaml): M̄ candidates × transport latencies, with the tip mass and the
# Coulomb friction drawn at random (seeded: the same spec gives the same runs).
#   tdc campaign config/campaign_arm_1dof.yaml --out campaign_arm_1dof
controller: config/tdcim.yaml
plant: config/arm_1dof.yaml
duration: 2.0                  # s per run
settle: 0.2                    # s left out of the settled metrics
grid:
  m_bar: [[0.1], [0.3], [0.5], [0.7]]
  latency: [0.0, 0.0003, 0.0006]
random:
  samples: 5
  seed: 1
  mass: {uniform: [0.8, 1.5]}                # kg at the tip
  coulomb_friction: {uniform: [2.0, 8.0]}    # N·m
