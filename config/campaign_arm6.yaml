# A robustness campaign of TDCIM (config/tdcim_arm6.yaml) on the Panda-class 6-DOF MuJoCo arm
# (config/arm6.yaml): three M̄ candidates (the tuned one, half and 1.5 times it) × transport
# latencies, with the payload at the flange drawn at random over the arm's 0-5 kg class.
#   tdc campaign config/campaign_arm6.yaml --out campaign_arm6
controller: config/tdcim_arm6.yaml
plant: config/arm6.yaml
duration: 3.0                  # s per run
settle: 0.5                    # s left out of the settled metrics
grid:
  m_bar:
    - [0.0375, 0.07, 0.0275, 0.0055, 0.006, 0.0033]     # half the tuned M̄
    - [0.075, 0.14, 0.055, 0.011, 0.012, 0.0066]        # config/tdcim_arm6.yaml
    - [0.1125, 0.21, 0.0825, 0.0165, 0.018, 0.0099]     # 1.5 times
  latency: [0.0, 0.0003, 0.0006]
random:
  samples: 4
  seed: 1
  mujoco.payload_mass: {uniform: [0.0, 5.0]}   # kg at the flange
