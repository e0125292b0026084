# The azimuth axis of paper 001 (eqs. 1–2): J·θ̈ + C_m·θ̇ + K_m·θ = K_cm·K_T·u, u in volts.
# The paper gives no physical values; the defaults are J_m = 0.01 kg·m²,
# ω_n = 5 rad/s, ζ_n = 0.05 and b = 1500 deg/(V·s²) = 26.18 rad/(V·s²) at nominal inertia:
# C_m = 2ζ_nω_nJ_m, K_m = ω_n²J_m, K_cm·K_T = b·J_m. The package works in radians.
# A working piece m at the arm radius r adds m·r² to J (paper cases: m = 0, 95 g, 120 g;
# `--set added_mass=0.095`); the plant is discretised exactly (ZOH) at the step period.
/**:
  ros__parameters:
    model: azimuth_stage
    joints: [azimuth]
    sample_period: 0.001            # L = 1 ms (s)
    inertia: 0.01                   # J_m (kg·m²)
    damping: 0.005                  # C_m = 2·0.05·5·0.01 (N·m·s/rad)
    stiffness: 0.25                 # K_m = 5²·0.01 (N·m/rad)
    torque_gain: 0.2617993877991494 # K_cm·K_T = 26.18 rad/(V·s²) · 0.01 kg·m² (N·m/V)
    added_mass: 0.0                 # m (kg): 0, 0.095, 0.120 in the paper
    arm_radius: 0.2                 # r (m)
    input_limit: 10.0               # amplifier input range |u| (V)
    resolver_resolution: 0.0002908882086657216  # 1 arcmin (rad); 16-bit RDC: 9.587379924285257e-05 (360°/2¹⁶)
    noise_std: 0.0                  # white measurement noise before quantisation (rad)
    noise_seed: 0
    initial_position: 0.0           # θ(0) (rad)
