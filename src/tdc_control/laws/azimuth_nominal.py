"""The nominal azimuth stage of paper 001, section 4, in SI units: the one place both the
laws' defaults (filtered TDC, LQR) and the plant model (``tdc_plant_sim.azimuth_stage``)
take it from. 001-eq. (2): θ̈ + 2ζ_nω_n·θ̇ + ω_n²·θ = b·u."""

from __future__ import annotations

import math

DEG = math.pi / 180.0
# b = 1500 deg/(V·s²) of paper 001, section 4, in rad/(V·s²).
NOMINAL_B_RAD = 1500.0 * DEG
NOMINAL_OMEGA_N = 5.0           # ω_n (rad/s)
NOMINAL_ZETA_N = 0.05           # ζ_n
