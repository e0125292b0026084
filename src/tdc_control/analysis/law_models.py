"""Linear models of the laws as polynomial transfer matrices in the delay operator q:
TDC (000-eq. 5), TDCIM (000-eq. 13), iPID (000-eq. 32) and filtered TDC (001-eqs. 7-11).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tdc_control.laws import FilteredTdc, IPid, Law, Tdc, Tdcim
from tdc_control.params import ConfigError

Array = np.ndarray


_D = np.array([1.0, -1.0])          # D = 1 − q


_ONE = np.array([1.0])


# ------------------------------------------------------------------ the law
@dataclass(frozen=True)
class LawModel:
    """Per joint, τ = Σ p_i ũ(k−i) + v, den_v(q)·v = (num_fixed + M̄·num_scaled)(q)·θ.

    Polynomials in q, ascending powers, shape (n, degree + 1) (zero-padded). ``m_bar`` is the
    inertia estimate each joint's v scales with (filtered TDC: 1/b̂)."""

    law: str
    sample_period: float
    m_bar: Array
    effort_poly: Array
    num_fixed: Array
    num_scaled: Array
    den: Array

    @property
    def n_joints(self) -> int:
        return int(self.m_bar.size)

    def with_m_bar(self, m_bar: Any) -> LawModel:
        values = np.broadcast_to(np.asarray(m_bar, dtype=float), self.m_bar.shape).copy()
        return replace(self, m_bar=values)


def _poly(*factors: Array | Sequence[float]) -> Array:
    result = np.array([1.0])
    for f in factors:
        result = np.convolve(result, np.asarray(f, dtype=float))
    return result


def _add(*polys: Array) -> Array:
    out = np.zeros(max(len(p) for p in polys))
    for p in polys:
        out[:len(p)] += p
    return out


def _stack(rows: Sequence[Array]) -> Array:
    width = max(len(r) for r in rows)
    out = np.zeros((len(rows), width))
    for i, r in enumerate(rows):
        out[i, :len(r)] = r
    return out


def law_model(law: Law) -> LawModel:
    """The linear form of a built law object (module docstring), per joint."""
    period = law.sample_period
    n = law.n_joints
    fixed, scaled, den, effort = [], [], [], []
    if isinstance(law, (Tdc, Tdcim)):
        g = law.gains
        m_bar = np.asarray(g.m_bar, dtype=float)
        for j in range(n):
            pd = _add(_poly(_D, _D) / period**2, g.k_d[j] * _D / period, g.k_p[j] * _ONE)
            if isinstance(law, Tdc):
                scaled.append(-pd)
                den.append(_ONE)
            else:
                scaled.append(-_poly(_add(_ONE, _D), pd))
                den.append(_D)
            fixed.append(np.zeros(1))
            effort.append(_ONE)
    elif isinstance(law, IPid):
        # K = M̄·K_D/L² (Table 1): M̄ = K·L²·/(K_D) with K_D = 1/T_D, scaled per joint.
        m_bar = law.k * law.t_d * period**2
        for j in range(n):
            bracket = _add(law.t_d[j] * _poly(_D, _D), period * _D,
                           period**2 / law.t_i[j] * _ONE)
            scaled.append(-law.k[j] / m_bar[j] * _poly(_add(_ONE, _D), bracket))
            fixed.append(np.zeros(1))
            den.append(_D)
            effort.append(_ONE)
    elif isinstance(law, FilteredTdc):
        m_bar = 1.0 / law.b_hat
        in_loop = law.filter_placement == 'tde_loop'
        for j in range(n):
            a_f0, a_f1 = float(law.a_f0[j]), float(law.a_f1[j])
            state_feedback = -_poly(_D, _add(law.k_p[j] * _ONE, law.k_d[j] / period * _D))
            bracket = -_add(_poly(_D, _D) / period**2,
                            2.0 * law.zeta_r[j] * law.omega_r[j] / period * _D,
                            law.omega_r[j]**2 * _ONE)
            if in_loop:
                fixed.append(state_feedback)
                scaled.append(a_f1 * bracket)
                effort.append(_ONE)
            else:
                fixed.append(a_f1 * state_feedback)
                scaled.append(a_f1 * bracket)
                effort.append(np.array([1.0 + a_f0, -a_f0]))
            den.append(_ONE)
    else:
        raise ConfigError(f'law: {law.name!r}: the loop analysis handles tdc, tdcim, ipid and '
                          'filtered_tdc')
    return LawModel(law.name, period, np.asarray(m_bar, dtype=float).copy(), _stack(effort),
                    _stack(fixed), _stack(scaled), _stack(den))
