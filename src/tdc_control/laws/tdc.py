"""Plain time-delay control (TDC), paper 000 section 2.1."""

from __future__ import annotations

from typing import Any

from tdc_control.laws.base import COMMON_SPECS, Array, Law
from tdc_control.laws.gains import TDC_GAIN_SPECS, TdcGains


class Tdc(Law):
    """Discrete TDC, 000-eq. (5):

        τ(k) = τ(k−1) − M̄·θ̈(k−1) + M̄·(θ̈_d(k) + K_D·ė(k) + K_P·e(k)),  e = θ_d − θ,

    with the time-delay estimate Ĥ(k) = τ(k−1) − M̄·θ̈(k−1) of eq. (4), θ̈(k−1) by the central
    difference of eq. (14) and θ̇(k) by the backward difference of eq. (15). θ̇_d(k), θ̈_d(k)
    come from the reference when it gives them, else from backward differences of θ_d.
    τ(k−1) is the effort actually applied (after saturation).
    """

    name = 'tdc'
    SPECS = COMMON_SPECS + TDC_GAIN_SPECS

    def __init__(self, n_joints: int, sample_period: float, m_bar: Any = 0.5,
                 k_d: Any = 20.0, k_p: Any = 100.0, effort_limit: Any = float('inf')) -> None:
        self.gains = TdcGains(n_joints, m_bar, k_d, k_p)
        super().__init__(n_joints, sample_period, effort_limit)

    def _compute(self, theta_d: Array, theta: Array, velocity_ref: Any,
                 acceleration_ref: Any) -> Array:
        g = self.gains
        if velocity_ref is None:
            velocity_ref = (theta_d - self._ref1) * self._inv_l
        else:
            velocity_ref = self._vector('velocity_ref', velocity_ref)
        if acceleration_ref is None:
            acceleration_ref = (theta_d - 2.0 * self._ref1 + self._ref2) * self._inv_l2
        else:
            acceleration_ref = self._vector('acceleration_ref', acceleration_ref)
        m_l2, m_kd_l, m_kp = g.scaled(self.sample_period)
        # Ĥ(k) = τ(k−1) − M̄·θ̈(k−1), θ̈(k−1) by eq. (14)                         eq. (4)
        self._tde = self._effort_prev - m_l2 * (theta - 2.0 * self._theta1 + self._theta2)
        # M̄·K_D·ė(k) with θ̇(k) = (θ(k) − θ(k−1))/L, eq. (15)
        m_error_rate = g.m_bar * g.k_d * velocity_ref - m_kd_l * (theta - self._theta1)
        return (self._tde + g.m_bar * acceleration_ref + m_error_rate
                + m_kp * (theta_d - theta))                                    # eq. (5)
