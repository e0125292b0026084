# Plain TDC (paper 000, eq. 5), the baseline TDCIM improves on, with the section-4 gains:
# M̄ = 0.5, K_D = 20, K_P = 100, L = 1 ms,
# tracking eq. (33) (10°, period 5 s; the package works in radians: 10° = 0.17453 rad).
# Stability bound (`tdc analyze --law tdc`, ZOH pure inertia M): with these K_D, K_P, L the
# loop is stable only for M̄/M < 1.960 (M̄ < 1.96 kg·m² on the 1 kg·m² arm).
/**:
  ros__parameters:
    law: tdc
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
