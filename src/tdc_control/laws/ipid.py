"""The integrated PID (iPID) on θ*, paper 000 section 3.2: exactly TDCIM in PID clothes."""

from __future__ import annotations

from typing import Any

import numpy as np

from tdc_control.laws.base import COMMON_SPECS, Law, Values, check_coefficients, error_star
from tdc_control.laws.gains import TDC_GAIN_SPECS, TdcGains, ipid_gains_from_tdcim
from tdc_control.laws.tde_effort import TDE_EFFORT_SPECS
from tdc_control.params import ConfigError, ParamSpec, spec_array

IPID_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('ipid.k', [], 'double_array',
              'iPID gain K (N·m/(rad·s); Table 1: M̄·K_D/L²); empty: derived from '
              'm_bar, k_d, k_p by Table 1.', gt=0.0, per_joint=1, allow_empty=True),
    ParamSpec('ipid.t_d', [], 'double_array',
              'iPID derivative time T_D (s); empty: 1/K_D (Table 1).', ge=0.0, per_joint=1,
              allow_empty=True),
    ParamSpec('ipid.t_i', [], 'double_array',
              'iPID integral time T_I (s); empty: K_D/K_P (Table 1). At least 1e-12 (1/T_I '
              'is used).', ge=1e-12, per_joint=1,
              allow_empty=True),
)
IPID_K_SPEC, IPID_T_D_SPEC, IPID_T_I_SPEC = IPID_SPECS


def ipid_effort(theta_d: Values, theta: Values, theta1: Values, theta2: Values, ref1: Values,
                effort_prev: Values, error_star_sum_prev: Values, c_derivative: Values,
                c_proportional: Values, c_integral: Values) -> tuple[Values, Values]:
    """Eq. (32) incrementally, for one joint (floats) or all (arrays): (τ(k), Σ_{j≤k} e*(j))."""
    e_star = error_star(theta_d, theta, theta1)                               # eq. (28)
    e_star_prev = error_star(ref1, theta1, theta2)
    error_star_sum = error_star_sum_prev + e_star
    return effort_prev + (c_derivative * (e_star - e_star_prev)
                          + c_proportional * e_star
                          + c_integral * error_star_sum), error_star_sum      # eq. (32)


class IPid(Law):
    """Discrete iPID of 000-eq. (32), in incremental form:

        τ(k) = τ(k−1) + L·τ_PID(k),
        τ_PID(k) = K·(T_D·(e*(k) − e*(k−1))/L + e*(k) + T_I⁻¹·L·Σ_{j≤k} e*(j)),

    with e*(k) = θ_d(k) − θ*(k) and θ*(k) = 2θ(k) − θ(k−1) (eqs. 26, 28). Summed from k = 1
    this is eq. (32), τ(k) = τ(0) + L·Σ τ_PID(j); the incremental form lets τ(k−1) be the
    effort actually applied, so saturation does not wind the outer sum up. With the gains
    of Table 1 it equals TDCIM, eq. (13), to round-off. (Eq. (31) is printed with e*(t) in
    the inner integral; the integrand is e*(σ). Eq. (30) as printed, with the outer L·Σ and
    M̄/L inside τ†, is off by a factor L and diverges; eq. (32) is the correct form.)
    τ(k−1), the base of the increment (TDCIM's estimate term by Table 1), is chosen by
    ``tde_effort`` and ``loop_delay`` as for TDCIM (:mod:`tdc_control.laws.tde_effort`).
    """

    name = 'ipid'
    family = 'imc'
    SPECS = COMMON_SPECS + TDE_EFFORT_SPECS + TDC_GAIN_SPECS + IPID_SPECS

    def __init__(self, n_joints: int, sample_period: float, m_bar: Any = 0.5,
                 k_d: Any = 20.0, k_p: Any = 100.0, ipid_k: Any = (), ipid_t_d: Any = (),
                 ipid_t_i: Any = (), effort_limit: Any = float('inf'),
                 tde_effort: str = 'measured', loop_delay: float = 0.0) -> None:
        ipid_k = spec_array(IPID_K_SPEC, ipid_k, n_joints)
        ipid_t_d = spec_array(IPID_T_D_SPEC, ipid_t_d, n_joints)
        ipid_t_i = spec_array(IPID_T_I_SPEC, ipid_t_i, n_joints)
        given = [v.size > 0 for v in (ipid_k, ipid_t_d, ipid_t_i)]
        if any(given) and not all(given):
            raise ConfigError('ipid.k, ipid.t_d, ipid.t_i: give all three or none (none: '
                              f'derived from m_bar, k_d, k_p by Table 1); got '
                              f'{ipid_k.tolist()!r}, {ipid_t_d.tolist()!r}, '
                              f'{ipid_t_i.tolist()!r}')
        if not all(given):
            gains = TdcGains(n_joints, m_bar, k_d, k_p)
            for name, values in (('k_d', gains.k_d), ('k_p', gains.k_p)):
                if (values <= 0).any():
                    raise ConfigError(f'{name}: {values.tolist()!r} must be > 0 for law ipid '
                                      'with ipid.k, ipid.t_d, ipid.t_i empty (Table 1 derives '
                                      'T_D = 1/K_D, T_I = K_D/K_P)')
            with np.errstate(over='ignore', divide='ignore', invalid='ignore'):
                ipid_k, ipid_t_d, ipid_t_i = ipid_gains_from_tdcim(
                    gains.m_bar, gains.k_d, gains.k_p, sample_period)
            derived = np.concatenate([ipid_k, ipid_t_d, ipid_t_i])
            if not np.all(np.isfinite(derived)) or not np.all(ipid_k > 0):
                raise ConfigError(f'k_d: {gains.k_d.tolist()!r} with k_p {gains.k_p.tolist()!r}'
                                  f', m_bar {gains.m_bar.tolist()!r}: Table 1 gives iPID gains '
                                  f'K, T_D, T_I = {ipid_k.tolist()!r}, {ipid_t_d.tolist()!r}, '
                                  f'{ipid_t_i.tolist()!r}; expected finite, K > 0')
        self.k, self.t_d, self.t_i = ipid_k, ipid_t_d, ipid_t_i
        super().__init__(n_joints, sample_period, effort_limit, tde_effort, loop_delay)
        # Constant factors of τ(k) − τ(k−1) = L·K·(T_D·Δe*/L + e* + L·Σe*/T_I).
        period = self.sample_period
        with np.errstate(over='ignore', divide='ignore', invalid='ignore', under='ignore'):
            self._c_derivative = self.k * self.t_d
            self._c_proportional = self.k * period
            self._c_integral = self.k * period * period / self.t_i
        check_coefficients('ipid.k, ipid.t_d, ipid.t_i', K_T_D=self._c_derivative,
                           L_K=self._c_proportional, L2_K_over_T_I=self._c_integral)

    def _constants(self) -> tuple[Any, ...]:
        return self._c_derivative, self._c_proportional, self._c_integral

    def _equation(self, theta_d: Values, theta: Values, effort_prev: Values,
                  velocity_ref: Any, acceleration_ref: Any, constants: tuple[Values, ...]
                  ) -> tuple[Values, Values, Any]:
        raw, error_star_sum = self._run(
            ipid_effort, theta_d, theta, self._theta1_v, self._theta2_v, self._ref1_v,
            effort_prev, self._error_star_sum_v, *constants)
        return raw, self._nan_v, error_star_sum

    def _commit(self, law_state: Any, effort_prev: Values) -> None:
        self._error_star_sum_v = law_state
