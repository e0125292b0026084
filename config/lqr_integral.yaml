# The optimal controller with integral action of paper 001, eqs. (3)–(6) (the baseline of
# Fig. 6(a)), on the augmented state [z, θ, θ̇] with ż = θ − θ_r (tracking form), designed by
# continuous LQR on the nominal azimuth stage (b = 1500 deg/(V·s²) = 26.18 rad/(V·s²),
# ω_n = 5 rad/s, ζ_n = 0.05) and run at L = 1 ms with backward-difference velocity.
# Weights tuned to the reference-model bandwidth of config/filtered_tdc.yaml (ω_r = 20 rad/s):
# Q = diag((ω_r³/b)², 0, 0), R = 1 puts the geometric mean of the closed-loop pole magnitudes
# at 20 rad/s (K_I = 305.6 V/(rad·s)). With added inertia it gets oscillatory (Fig. 6(a)).
# Reference: a 5° step (0.087266 rad) at t = 0.1 s.
/**:
  ros__parameters:
    law: lqr_integral
    joints: [azimuth]
    sample_period: 0.001                   # L (s)
    lqr:
      q: [93377.60284477848, 0.0, 0.0]     # diag(Q) for [z, θ, θ̇]
      r: [1.0]                             # R
      b: [26.179938779914945]              # design b (rad/(V·s²)) = 1500 deg/(V·s²)
      omega_n: [5.0]                       # design ω_n (rad/s)
      zeta_n: [0.05]                       # design ζ_n
    effort_limit: [10.0]                   # |u| limit (V)
    reference:
      generator: step
      amplitude: [0.08726646259971647]     # 5° (rad)
      start_time: 0.1                      # s
      offset: [0.0]
