"""Plain time-delay control (TDC), paper 000 section 2.1."""

from __future__ import annotations

from typing import Any

from tdc_control.laws.base import COMMON_SPECS, Law, Values
from tdc_control.laws.gains import TDC_GAIN_SPECS, TdcGains
from tdc_control.laws.tde_effort import TDE_EFFORT_SPECS


def tdc_effort(theta_d: Values, theta: Values, theta1: Values, theta2: Values, ref1: Values,
               ref2: Values, effort_prev: Values, velocity_ref: Values | None,
               acceleration_ref: Values | None, m_bar: Values, k_d: Values, m_l2: Values,
               m_kd_l: Values, m_kp: Values, inv_l: Values, inv_l2: Values
               ) -> tuple[Values, Values]:
    """Eq. (5) for one joint (floats) or all (arrays): (τ(k), Ĥ(k)). θ̇_d, θ̈_d by backward
    differences of θ_d where not given (None)."""
    if velocity_ref is None:
        velocity_ref = (theta_d - ref1) * inv_l
    if acceleration_ref is None:
        acceleration_ref = (theta_d - 2.0 * ref1 + ref2) * inv_l2
    # Ĥ(k) = τ(k−1) − M̄·θ̈(k−1), θ̈(k−1) by eq. (14)                           eq. (4)
    tde = effort_prev - m_l2 * (theta - 2.0 * theta1 + theta2)
    # M̄·K_D·ė(k) with θ̇(k) = (θ(k) − θ(k−1))/L, eq. (15)
    m_error_rate = m_bar * k_d * velocity_ref - m_kd_l * (theta - theta1)
    return (tde + m_bar * acceleration_ref + m_error_rate
            + m_kp * (theta_d - theta)), tde                                  # eq. (5)


class Tdc(Law):
    """Discrete TDC, 000-eq. (5):

        τ(k) = τ(k−1) − M̄·θ̈(k−1) + M̄·(θ̈_d(k) + K_D·ė(k) + K_P·e(k)),  e = θ_d − θ,

    with the time-delay estimate Ĥ(k) = τ(k−1) − M̄·θ̈(k−1) of eq. (4), θ̈(k−1) by the central
    difference of eq. (14) and θ̇(k) by the backward difference of eq. (15). θ̇_d(k), θ̈_d(k)
    come from the reference when it gives them, else from backward differences of θ_d.
    τ(k−1) is the effort actually applied (after saturation): the law's last command, the
    reported effort or the commands aligned with the loop delay, by ``tde_effort`` and
    ``loop_delay`` (:mod:`tdc_control.laws.tde_effort`).
    """

    name = 'tdc'
    SPECS = COMMON_SPECS + TDE_EFFORT_SPECS + TDC_GAIN_SPECS

    def __init__(self, n_joints: int, sample_period: float, m_bar: Any = 0.5,
                 k_d: Any = 20.0, k_p: Any = 100.0, effort_limit: Any = float('inf'),
                 tde_effort: str = 'measured', loop_delay: float = 0.0) -> None:
        self.gains = TdcGains(n_joints, m_bar, k_d, k_p)
        super().__init__(n_joints, sample_period, effort_limit, tde_effort, loop_delay)

    def _constants(self) -> tuple[Any, ...]:
        g = self.gains
        return (g.m_bar, g.k_d, *g.scaled(self.sample_period), self._inv_l, self._inv_l2)

    def _equation(self, theta_d: Values, theta: Values, effort_prev: Values,
                  velocity_ref: Any, acceleration_ref: Any, constants: tuple[Values, ...]
                  ) -> tuple[Values, Values, Any]:
        raw, tde = self._run(
            tdc_effort, theta_d, theta, self._theta1_v, self._theta2_v, self._ref1_v,
            self._ref2_v, effort_prev, self._vectors.optional('velocity_ref', velocity_ref),
            self._vectors.optional('acceleration_ref', acceleration_ref), *constants)
        return raw, tde, None
