# TDCIM (paper 000, eq. 13) with the section-4 gains: M̄ = 0.5, K_D = 20, K_P = 100, L = 1 ms,
# tracking eq. (33) (10°, period 5 s; the package works in radians: 10° = 0.17453 rad).
# Stability bound (`tdc analyze --law tdcim`, ZOH pure inertia M): with these K_D, K_P, L the
# loop is stable only for M̄/M < 0.6253; M̄ = 0.5 on the 1 kg·m² arm is at 80 % of it.
/**:
  ros__parameters:
    law: tdcim
    joints: [joint1]
    sample_period: 0.001       # L (s)
    m_bar: [0.5]               # M̄ (kg·m²)
    k_d: [20.0]                # K_D (1/s)
    k_p: [100.0]               # K_P (1/s²)
    effort_limit: [100.0]      # |τ| limit (N·m)
    reference:
      generator: eq33
      amplitude: [0.17453292519943295]   # 10° (rad)
      frequency: [0.2]                   # 1/5 Hz: eq. (33) has 2πt/5
      start_time: 0.0
      offset: [0.0]
