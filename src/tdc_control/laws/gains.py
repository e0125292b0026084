"""TDC gains and the TDCIM ↔ iPID gain map of paper 000, Table 1.

Table 1 (correct for eq. (32) as printed):  K = M̄·K_D / L²,  T_D = 1 / K_D,  T_I = K_D / K_P.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tdc_control.params import ParamSpec, joint_array, positive_float, spec_array

Array = np.ndarray

TDC_GAIN_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('m_bar', [0.5], 'double_array',
              'M̄: constant diagonal estimate of the inertia (kg·m²), per joint (000-eq. 2). '
              'Too large a ratio M̄/M makes the loop unstable: see `tdc analyze --law`.',
              gt=0.0, per_joint=1),
    ParamSpec('k_d', [20.0], 'double_array',
              'K_D: derivative gain of the error dynamics ë + K_D ė + K_P e = 0 (1/s), '
              'per joint (000-eq. 3).', ge=0.0, per_joint=1),
    ParamSpec('k_p', [100.0], 'double_array',
              'K_P: proportional gain of the error dynamics (1/s²), per joint (000-eq. 3).',
              ge=0.0, per_joint=1),
)
M_BAR_SPEC, K_D_SPEC, K_P_SPEC = TDC_GAIN_SPECS


class TdcGains:
    """Validated M̄ > 0, K_D ≥ 0, K_P ≥ 0 per joint (length 1 broadcasts to n)."""

    def __init__(self, n_joints: int, m_bar: Any, k_d: Any, k_p: Any) -> None:
        self.m_bar = spec_array(M_BAR_SPEC, m_bar, n_joints)
        self.k_d = spec_array(K_D_SPEC, k_d, n_joints)
        self.k_p = spec_array(K_P_SPEC, k_p, n_joints)
        self._scaled: tuple[float, tuple[Array, Array, Array]] | None = None

    def scaled(self, sample_period: float) -> tuple[Array, Array, Array]:
        """(M̄/L², M̄·K_D/L, M̄·K_P) per joint: the constant factors of eqs. (5) and (13)."""
        if self._scaled is None or self._scaled[0] != sample_period:
            m = self.m_bar
            self._scaled = (sample_period, (m / sample_period**2, m * self.k_d / sample_period,
                                            m * self.k_p))
        return self._scaled[1]


def ipid_gains_from_tdcim(m_bar: Any, k_d: Any, k_p: Any,
                          sample_period: float) -> tuple[Array, Array, Array]:
    """Table 1: TDCIM (M̄, K_D, K_P) at period L → iPID (K, T_D, T_I).

    K = M̄·K_D/L², T_D = 1/K_D, T_I = K_D/K_P. Needs K_D > 0 and K_P > 0 (T_D and T_I
    would be infinite otherwise).
    """
    period = positive_float('sample_period', sample_period)
    m = np.atleast_1d(np.asarray(m_bar, dtype=float))
    n = max(m.size, np.size(k_d), np.size(k_p))
    m = joint_array('m_bar', m_bar, n, positive=True)
    kd = joint_array('k_d', k_d, n, positive=True)
    kp = joint_array('k_p', k_p, n, positive=True)
    return m * kd / period**2, 1.0 / kd, kd / kp


def tdcim_gains_from_ipid(k: Any, t_d: Any, t_i: Any,
                          sample_period: float) -> tuple[Array, Array, Array]:
    """Inverse of Table 1: iPID (K, T_D, T_I) → TDCIM (M̄, K_D, K_P).

    K_D = 1/T_D, K_P = K_D/T_I, M̄ = K·L²/K_D = K·L²·T_D.
    """
    period = positive_float('sample_period', sample_period)
    n = max(np.size(k), np.size(t_d), np.size(t_i))
    gain = joint_array('ipid.k', k, n, positive=True)
    td = joint_array('ipid.t_d', t_d, n, positive=True)
    ti = joint_array('ipid.t_i', t_i, n, positive=True)
    k_d = 1.0 / td
    return gain * period**2 * td, k_d, k_d / ti
