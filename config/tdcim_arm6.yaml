# TDCIM (paper 000, eq. 13) on the 6-DOF arm of config/arm6.yaml: six joints, 18 gains
# (M̄, K_D, K_P per joint). K_D, K_P: critically damped error dynamics, ω_n = 15 rad/s on the
# arm joints and 20 rad/s on the wrist. M̄ from the older pure-inertia bound of `tdc tune`
# (safety 0.5 over the whole joint range), rounded down. The coupled-loop analysis
# (`tdc analyze --controller config/tdcim_arm6.yaml --plant config/arm6.yaml`) puts it just
# below TDCIM's lower edge at the offset pose (spectral radius 1.001; all M̄ × 1.08 … 2.9 is
# stable there): in `tdc sim` the model's 0.5 ms semi-implicit step and its Coulomb
# friction carry that mode (with RK4 at 0.1 ms and no friction it grows); test_arm6 checks
# tracking over sampled configurations with the 5 kg payload. Over the whole joint range no
# diagonal M̄ is robust at these gains; `tdc tune` says what would make one exist.
# Each joint tracks its own eq. (33) shape (amplitude, frequency) about an offset posture.
/**:
  ros__parameters:
    law: tdcim
    joints: [joint1, joint2, joint3, joint4, joint5, joint6]
    sample_period: 0.001                                # L (s)
    m_bar: [0.075, 0.14, 0.055, 0.011, 0.012, 0.0066]  # M̄ (kg·m²)
    k_d: [30.0, 30.0, 30.0, 40.0, 40.0, 40.0]           # K_D (1/s)
    k_p: [225.0, 225.0, 225.0, 400.0, 400.0, 400.0]     # K_P (1/s²)
    effort_limit: [150.0, 150.0, 80.0, 30.0, 30.0, 15.0]  # |τ| (N·m)
    reference:
      generator: eq33
      amplitude: [0.5, 0.4, 0.4, 0.6, 0.5, 0.8]         # rad
      frequency: [0.2, 0.25, 0.3, 0.4, 0.35, 0.5]       # Hz
      start_time: 0.0
      offset: [0.0, 0.2, 0.3, 0.0, -0.8, 0.0]           # rad
