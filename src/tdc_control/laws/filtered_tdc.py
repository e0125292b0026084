"""Time-delay control with state feedback and a first-order filter, paper 001 section 3.2.

Defaults for the state feedback (the paper gives none): K_p, K_d place the inner loop
(plant + u_s) at ω = 30 rad/s, ζ = 0.7 on the nominal azimuth stage (b = 26.18 rad/(V·s²),
ω_n = 5 rad/s, ζ_n = 0.05): θ̈ + (2ζ_nω_n + b·K_d)·θ̇ + (ω_n² + b·K_p)·θ = b·u_T gives

    K_p = (ω² − ω_n²)/b = 33.42 V/rad,   K_d = (2ζω − 2ζ_nω_n)/b = 1.585 V·s/rad

(:func:`state_feedback_gains`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tdc_control.laws.azimuth_nominal import NOMINAL_B_RAD, NOMINAL_OMEGA_N, NOMINAL_ZETA_N
from tdc_control.laws.base import (
    COMMON_SPECS,
    Array,
    JointVector,
    Law,
    LawHistory,
    Values,
    acceleration_prev,
    check_coefficients,
    velocity,
)
from tdc_control.laws.tde_effort import TDE_EFFORT_SPECS
from tdc_control.params import ConfigError, ParamSpec, spec_array

FILTER_PLACEMENTS = ('tde_loop', 'command')

NOMINAL_B = NOMINAL_B_RAD    # the nominal azimuth stage of paper 001 (b = 1500 deg/(V·s²))
INNER_OMEGA = 30.0
INNER_ZETA = 0.7


def state_feedback_gains(b: float, omega_n: float, zeta_n: float, omega: float,
                         zeta: float) -> tuple[float, float]:
    """(K_p, K_d) placing θ̈ + 2ζωθ̇ + ω²θ = b·u_T for the plant of 001-eq. (2) under
    u = u_T − K_p·θ − K_d·θ̇:  K_p = (ω² − ω_n²)/b,  K_d = (2ζω − 2ζ_nω_n)/b."""
    return (omega**2 - omega_n**2) / b, (2.0 * zeta * omega - 2.0 * zeta_n * omega_n) / b


DEFAULT_K_P, DEFAULT_K_D = state_feedback_gains(NOMINAL_B, NOMINAL_OMEGA_N, NOMINAL_ZETA_N,
                                                INNER_OMEGA, INNER_ZETA)


def filter_coefficients(omega_c: Array, sample_period: float) -> tuple[Array, Array]:
    """001-eq. (10): a_f0 = 1/(1 + ω_c·L), a_f1 = ω_c·L/(1 + ω_c·L) (ω_c = ∞: no filter)."""
    a_f1 = 1.0 / (1.0 + 1.0 / (omega_c * sample_period))
    return 1.0 - a_f1, a_f1


FILTERED_TDC_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('b_hat', [NOMINAL_B], 'double_array',
              'b̂: estimate of the control input gain (rad/(V·s²)), per joint; paper 001 '
              'section 4: 1500 deg/(V·s²) = 26.18 rad/(V·s²). At least 1e-12 (1/b̂ is used).',
              ge=1e-12, per_joint=1),
    ParamSpec('omega_r', [20.0], 'double_array',
              'ω_r: natural frequency of the reference model, 001-eq. (7) (rad/s).',
              gt=0.0, per_joint=1),
    ParamSpec('zeta_r', [1.0], 'double_array',
              'ζ_r: damping ratio of the reference model, 001-eq. (7).', ge=0.0, per_joint=1),
    ParamSpec('omega_c', [500.0], 'double_array',
              'ω_c: cut-off of the first-order filter, 001-eq. (10) (rad/s); .inf: none. At '
              'least 1e-12 (1/a_f1 is used).', ge=1e-12, finite=False, per_joint=1),
    ParamSpec('state_feedback.k_p', [DEFAULT_K_P], 'double_array',
              'K_p of u_s = −K_p·θ − K_d·θ̇, 001-eq. (11) (V/rad); default places the inner '
              'loop at ω = 30 rad/s, ζ = 0.7 on the nominal plant: (ω² − ω_n²)/b.',
              per_joint=1),
    ParamSpec('state_feedback.k_d', [DEFAULT_K_D], 'double_array',
              'K_d of u_s (V·s/rad); default (2ζω − 2ζ_nω_n)/b.', per_joint=1),
    ParamSpec('filter_placement', 'tde_loop', 'string',
              'tde_loop: the filter inside the time-delay estimate as 001-eqs. (9)–(10) write '
              'it (exactly b̂ → b̂/a_f1, no low-pass); command: the same filter on the '
              'command, outside the estimate (a real low-pass).', choices=FILTER_PLACEMENTS),
)
_SPEC = {spec.name: spec for spec in FILTERED_TDC_SPECS}


def state_feedback(theta: Values, theta_prev: Values, k_p: Values, k_d: Values,
                   inv_l: Values) -> Values:
    """u_s = −K_p·θ − K_d·(θ − θ_prev)/L, 001-eq. (11)."""
    return -k_p * theta - k_d * (theta - theta_prev) * inv_l


def filtered_tdc_effort(theta_d: Values, theta: Values, theta1: Values, theta2: Values,
                        effort_prev: Values, effort_prev2: Values, k_p: Values, k_d: Values,
                        inv_b: Values, w2: Values, two_zeta_w: Values, a_f0: Values,
                        a_f1: Values, inv_l: Values, inv_l2: Values, in_loop: bool
                        ) -> tuple[Values, Values]:
    """001-eqs. (9)–(11) for one joint (floats) or all (arrays; ``in_loop`` the same for
    every joint): (u(k), the estimate u_T(k−1) − θ̈̂(k−1)/b̂). See :class:`FilteredTdc`."""
    u_s = state_feedback(theta, theta1, k_p, k_d, inv_l)
    u_s_prev = state_feedback(theta1, theta2, k_p, k_d, inv_l)
    if in_loop:
        u_t_prev = effort_prev - u_s_prev
    else:
        v_prev = (effort_prev - a_f0 * effort_prev2) / a_f1
        u_t_prev = v_prev - u_s_prev
    acceleration = acceleration_prev(theta, theta1, theta2, inv_l2)
    tde = u_t_prev - acceleration * inv_b
    delta = inv_b * (-acceleration - w2 * theta
                     - two_zeta_w * velocity(theta, theta1, inv_l) + w2 * theta_d)
    if in_loop:
        u_t_in = u_t_prev + delta                                       # eq. (9)
        u_t = a_f0 * u_t_prev + a_f1 * u_t_in                           # eq. (10)
        return u_t + u_s, tde                                           # eq. (11)
    command = u_t_prev + delta + u_s                                    # eqs. (9), (11)
    return a_f0 * effort_prev + a_f1 * command, tde                     # filter on command


class FilteredTdc(Law):
    """Discrete TDC with state feedback, 001-eqs. (9)–(11) (hats as corrected in the README):

        u_s(k)  = −K_p·θ(k) − K_d·θ̇̂(k)                                           (11)
        Δ(k)    = (1/b̂)·[−θ̈̂(k−1) − ω_r²·θ(k) − 2ζ_rω_r·θ̇̂(k) + ω_r²·θ_r(k)]
        u_T'(k) = u_T(k−1) + Δ(k)                                                 (9)
        u_T(k)  = a_f0·u_T(k−1) + a_f1·u_T'(k)                                   (10)
        u(k)    = u_T(k) + u_s(k)                                                 (11)

    with θ̇̂(k) = (θ(k) − θ(k−1))/L, θ̈̂(k−1) = (θ(k) − 2θ(k−1) + θ(k−2))/L². The bracket makes
    the closed loop follow the reference model of eq. (7), θ̈ + 2ζ_rω_rθ̇ + ω_r²θ = ω_r²θ_r.

    Because a_f0 + a_f1 = 1, eqs. (9)–(10) collapse to u_T(k) = u_T(k−1) + a_f1·Δ(k): with
    ``filter_placement = 'tde_loop'`` (the paper's form, default) this law *is* the unfiltered
    law (ω_c = ∞) with b̂ replaced by b̂/a_f1, to round-off (tested). It raises the margins
    but does not low-pass anything. ``'command'`` instead runs the unfiltered TDC
    (u_T(k) = u_T(k−1) + Δ(k)) and passes the command v = u_T + u_s through the same filter,
    u(k) = a_f0·u(k−1) + a_f1·v(k): a real low-pass outside the estimate.

    No windup, bumpless start: u_T(k−1) is never a stored controller output but is recovered
    from the effort actually applied, u_T(k−1) = u(k−1) − u_s(k−1) (tde_loop), or
    v(k−1) = (u(k−1) − a_f0·u(k−2))/a_f1, u_T(k−1) = v(k−1) − u_s(k−1) (command), with
    u_s(k−1) from θ(k−1), θ(k−2). So a saturated or externally limited effort enters the
    time-delay estimate as applied, and the law starts from any other law's history
    (u(k−2) = u(k−1) when that history does not carry it). ``velocity_ref`` and
    ``acceleration_ref`` are not used: the reference model shapes the response to θ_r.
    ``time_delay_estimate`` is u_T(k−1) − θ̈̂(k−1)/b̂ (V), the estimate of eq. (9).
    The u(k−1) it is recovered from is chosen by ``tde_effort`` and ``loop_delay``
    (:mod:`tdc_control.laws.tde_effort`); ``aligned`` only with ``filter_placement
    tde_loop`` (the command placement needs u(k−1) itself as its filter state).
    """

    name = 'filtered_tdc'
    SPECS = COMMON_SPECS + TDE_EFFORT_SPECS + FILTERED_TDC_SPECS
    _effort_prev2 = JointVector()
    _effort_prev2_v: Values

    def __init__(self, n_joints: int, sample_period: float, b_hat: Any = NOMINAL_B,
                 omega_r: Any = 20.0, zeta_r: Any = 1.0, omega_c: Any = 500.0,
                 state_feedback_k_p: Any = DEFAULT_K_P, state_feedback_k_d: Any = DEFAULT_K_D,
                 filter_placement: str = 'tde_loop', effort_limit: Any = float('inf'),
                 tde_effort: str = 'measured', loop_delay: float = 0.0) -> None:
        self.b_hat = spec_array(_SPEC['b_hat'], b_hat, n_joints)
        self.omega_r = spec_array(_SPEC['omega_r'], omega_r, n_joints)
        self.zeta_r = spec_array(_SPEC['zeta_r'], zeta_r, n_joints)
        self.omega_c = spec_array(_SPEC['omega_c'], omega_c, n_joints)
        self.k_p = spec_array(_SPEC['state_feedback.k_p'], state_feedback_k_p, n_joints)
        self.k_d = spec_array(_SPEC['state_feedback.k_d'], state_feedback_k_d, n_joints)
        self.filter_placement = _SPEC['filter_placement'].check(filter_placement)
        super().__init__(n_joints, sample_period, effort_limit, tde_effort, loop_delay)
        if self.tde.kind == 'aligned' and self.filter_placement != 'tde_loop':
            raise ConfigError(f'tde_effort: aligned with filter_placement '
                              f'{self.filter_placement!r}: the command placement recovers its '
                              'filter state from u(k−1) itself; expected filter_placement '
                              'tde_loop, or tde_effort commanded or measured')
        with np.errstate(over='ignore', divide='ignore', invalid='ignore', under='ignore'):
            self.a_f0, self.a_f1 = filter_coefficients(self.omega_c, self.sample_period)
            self._inv_b = 1.0 / self.b_hat
            inv_a_f1 = 1.0 / self.a_f1
        check_coefficients('omega_c', a_f1=self.a_f1, inv_a_f1=inv_a_f1)
        check_coefficients('b_hat', inv_b_hat=self._inv_b)
        self._w2 = self.omega_r**2
        self._2zw = 2.0 * self.zeta_r * self.omega_r
        self._in_loop = self.filter_placement == 'tde_loop'

    # ----------------------------------------------------------------- state
    def _reset_law_state(self, history: LawHistory | None) -> None:
        # u(k−2): the filter state of the command placement (u(k−1) when not known).
        self._effort_prev2 = self._effort_prev.copy()
        if history is not None and history.law == self.name and 'effort_prev2' in history.extra:
            self._effort_prev2 = self._vectors.finite('effort_prev2',
                                                      history.extra['effort_prev2'])

    def _law_state(self) -> dict[str, Array]:
        return {'effort_prev2': self._effort_prev2.copy()}

    # ----------------------------------------------------------------- one sample
    def _constants(self) -> tuple[Any, ...]:
        return (self.k_p, self.k_d, self._inv_b, self._w2, self._2zw, self.a_f0, self.a_f1,
                self._inv_l, self._inv_l2)

    def _equation(self, theta_d: Values, theta: Values, effort_prev: Values,
                  velocity_ref: Any, acceleration_ref: Any, constants: tuple[Values, ...]
                  ) -> tuple[Values, Values, Any]:
        # One placement for all joints: a branch in the kernel, per joint or once.
        in_loop = [self._in_loop] * self.n_joints if self._scalar else self._in_loop
        raw, tde = self._run(filtered_tdc_effort, theta_d, theta, self._theta1_v,
                             self._theta2_v, effort_prev, self._effort_prev2_v, *constants,
                             in_loop)
        return raw, tde, None

    def _commit(self, law_state: Any, effort_prev: Values) -> None:
        self._effort_prev2_v = effort_prev
