# TDCIM (paper 000, eq. 13) on the planar 2-link arm of config/arm_2link.yaml.
# K_D = 10, K_P = 25: critically damped error dynamics (ω_n = 5 rad/s); these low gains keep
# TDCIM's stable window of M̄/M (0.020 … 0.646 on a pure inertia) wider than the spread of
# the arm's coupled inertia. M̄ from `tdc tune --plant config/arm_2link.yaml --k-d 10
# --k-p 25` (safety 0.5, 256 samples), rounded down; the bound it reports is
# [0.0818, 0.00651] kg·m².
/**:
  ros__parameters:
    law: tdcim
    joints: [joint1, joint2]
    sample_period: 0.001            # L (s)
    m_bar: [0.0408, 0.00325]        # M̄ (kg·m²)
    k_d: [10.0, 10.0]               # K_D (1/s)
    k_p: [25.0, 25.0]               # K_P (1/s²)
    effort_limit: [100.0, 50.0]     # |τ| (N·m)
    reference:
      generator: eq33
      amplitude: [0.5, 0.6]         # rad
      frequency: [0.2, 0.3]         # Hz
      start_time: 0.0
      offset: [0.3, 0.4]            # rad
