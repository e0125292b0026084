"""Time-delay control with internal model (TDCIM), paper 000 sections 2.2 and 3.1."""

from __future__ import annotations

from typing import Any

from tdc_control.laws.base import COMMON_SPECS, JointVector, Law, LawHistory, Values
from tdc_control.laws.gains import TDC_GAIN_SPECS, TdcGains
from tdc_control.laws.tde_effort import TDE_EFFORT_SPECS


def tdcim_effort(theta_d: Values, theta: Values, theta1: Values, theta2: Values,
                 ref1: Values, effort_prev: Values, theta_delta_prev: Values, m_l2: Values,
                 m_kd_l: Values, m_kp: Values) -> tuple[Values, Values, Values]:
    """Eq. (13) for one joint (floats) or all (arrays): (τ(k), Ĥ(k), θ_δ(k)).

    Each term carries its constant factor precomputed per joint (M̄/L², M̄·K_D/L, M̄·K_P).
    """
    error = theta_d - theta
    theta_delta = theta_delta_prev + error                                      # eq. (17)
    # M̄·θ̈_δ(k) = M̄·(θ_d(k) − θ_d(k−1) − θ(k) + θ(k−1))/L²                      eq. (18)
    m_acc_delta = m_l2 * (error - ref1 + theta1)
    # M̄·K_D·(θ̇_δ(k) − θ̇(k)) = M̄·K_D·((θ_d(k) − θ(k)) − (θ(k) − θ(k−1)))/L      eqs. (15, 18)
    m_rate = m_kd_l * (error - theta + theta1)
    # Ĥ(k) = τ(k−1) − M̄·θ̈(k−1), θ̈(k−1) = (θ(k) − 2θ(k−1) + θ(k−2))/L²            eqs. (4, 14)
    tde = effort_prev - m_l2 * (theta - 2.0 * theta1 + theta2)
    return (tde + m_acc_delta + m_rate + m_kp * (theta_delta - theta),        # eq. (13)
            tde, theta_delta)


class Tdcim(Law):
    """Discrete TDCIM in its structural form, 000-eq. (13):

        τ(k) = τ(k−1) − M̄·θ̈(k−1)
               + M̄·(θ̈_δ(k) + K_D·(θ̇_δ(k) − θ̇(k)) + K_P·(θ_δ(k) − θ(k)))

    with θ̈(k−1) by eq. (14), θ̇(k) by eq. (15), the IMC state of eq. (17)
    θ_δ(k) = θ_δ(k−1) + θ_d(k) − θ(k), and its differences of eq. (18):
    θ̇_δ(k) = (θ_d(k) − θ(k))/L, θ̈_δ(k) = (θ_d(k) − θ_d(k−1) − θ(k) + θ(k−1))/L².

    ``reset()`` sets θ_δ(k−1) = θ(k−1), i.e. the IMC feedback θ_δ(k−1) − θ(k) is zero before
    control starts, which gives θ_δ(0) = θ_d(0) as in eq. (20). (The paper's text says
    "k < 10" there: a transcription error for "k < 1".) Eq. (13) needs no assumption
    θ_d(0) = θ(0); eq. (24) does, and iPID matches this form exactly without it because the
    shared state Σe* = θ_δ − θ is carried across (see :class:`~tdc_control.laws.ipid.IPid`).
    τ(k−1) of the estimate is chosen by ``tde_effort`` and ``loop_delay``
    (:mod:`tdc_control.laws.tde_effort`).
    """

    name = 'tdcim'
    family = 'imc'
    SPECS = COMMON_SPECS + TDE_EFFORT_SPECS + TDC_GAIN_SPECS
    _theta_delta = JointVector()
    _theta_delta_v: Values

    def __init__(self, n_joints: int, sample_period: float, m_bar: Any = 0.5,
                 k_d: Any = 20.0, k_p: Any = 100.0, effort_limit: Any = float('inf'),
                 tde_effort: str = 'measured', loop_delay: float = 0.0) -> None:
        self.gains = TdcGains(n_joints, m_bar, k_d, k_p)
        super().__init__(n_joints, sample_period, effort_limit, tde_effort, loop_delay)

    def _reset_law_state(self, history: LawHistory | None) -> None:
        # θ_δ(k−1) = θ(k−1) + Σ_{j≤k−1} e*(j): the IMC state in terms of the shared sum.
        self._theta_delta = self._theta1 + self._error_star_sum

    def _constants(self) -> tuple[Any, ...]:
        return self.gains.scaled(self.sample_period)

    def _equation(self, theta_d: Values, theta: Values, effort_prev: Values,
                  velocity_ref: Any, acceleration_ref: Any, constants: tuple[Values, ...]
                  ) -> tuple[Values, Values, Any]:
        raw, tde, theta_delta = self._run(
            tdcim_effort, theta_d, theta, self._theta1_v, self._theta2_v, self._ref1_v,
            effort_prev, self._theta_delta_v, *constants)
        return raw, tde, theta_delta

    def _commit(self, law_state: Any, effort_prev: Values) -> None:
        self._theta_delta_v = law_state

    def history(self) -> LawHistory:
        history = super().history()
        history.error_star_sum = self._theta_delta - self._theta1
        return history
