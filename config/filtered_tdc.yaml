# Time-delay control with state feedback and a first-order filter, paper 001 eqs. (9)–(11),
# with the section-4 values: ω_c = 500 rad/s, ω_r = 20 rad/s, ζ_r = 1, L = 1 ms,
# b̂ = 1500 deg/(V·s²) = 26.18 rad/(V·s²) (the package works in radians).
# State feedback (not in the paper): inner loop at ω = 30 rad/s, ζ = 0.7 on the nominal plant,
# K_p = (ω² − ω_n²)/b = (900 − 25)/26.18, K_d = (2ζω − 2ζ_nω_n)/b = (42 − 0.5)/26.18.
# filter_placement tde_loop (eqs. 9–10 as written) is exactly b̂ → b̂/a_f1 = 3·b̂ here; it is
# not a low-pass. `tdc analyze --controller config/filtered_tdc.yaml --plant
# config/azimuth_stage.yaml --deg` prints the margins (GM 15.0 dB, PM 70.0° here): stable for
# b̂ > 797 deg/(V·s²) = 13.92 rad/(V·s²) without the filter (so b̂ = 300 deg/(V·s²) is
# unstable, Fig. 4) and for b̂ > 266 deg/(V·s²) = 4.64 rad/(V·s²) with it.
# Reference: a 5° step (0.087266 rad) at t = 0.1 s.
/**:
  ros__parameters:
    law: filtered_tdc
    joints: [azimuth]
    sample_period: 0.001                   # L (s)
    b_hat: [26.179938779914945]            # b̂ = 1500 deg/(V·s²) (rad/(V·s²))
    omega_r: [20.0]                        # ω_r (rad/s)
    zeta_r: [1.0]                          # ζ_r
    omega_c: [500.0]                       # ω_c (rad/s): a_f0 = 1/1.5, a_f1 = 0.5/1.5
    filter_placement: tde_loop             # tde_loop (paper) or command
    state_feedback:
      k_p: [33.42253804929802]             # K_p (V/rad)
      k_d: [1.5852085657380186]            # K_d (V·s/rad)
    effort_limit: [10.0]                   # |u| limit (V)
    reference:
      generator: step
      amplitude: [0.08726646259971647]     # 5° (rad)
      start_time: 0.1                      # s
      offset: [0.0]
