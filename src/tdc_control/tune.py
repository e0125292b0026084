"""Choosing M̄ from a model: sample the configuration space, bound M̄ by the law's stability.

Paper 000's TDC family estimates the inertia by a constant diagonal M̄ (000-eq. 2); on a pure
inertia M the discrete loop is stable only for M̄/M below the critical ratio r_crit of the
law and gains (:func:`tdc_control.stability.critical_inertia_ratio`). A manipulator's M(θ)
changes with the configuration and couples the joints, so:

1. The configuration space (the model's joint ranges, ±π where a joint has none) is sampled
   by a Halton sequence (deterministic, well spread; ``scipy.stats.qmc``), and M(θ) is
   evaluated at each sample (closed form, or ``mj_fullM`` for MuJoCo models).
2. Per joint, the diagonal's range [min_θ M_jj, max_θ M_jj] is reported; the issue's bound
   M̄_j ≤ r_crit,j · min_θ M_jj is necessary but not sufficient for coupled joints:
3. Coupling. Linearised about θ with the gains alike on every joint, the loop decouples
   along the eigenvectors of M(θ)⁻¹M̄, so it is stable iff every eigenvalue of
   M̄^½·M(θ)⁻¹·M̄^½ is below r_crit. At the time-delay loop's frequencies each joint sees the
   inertia it has with the other joints free, E_j(θ) = 1/(M(θ)⁻¹)_jj ≤ M_jj (the Schur
   complement). With E = diag(min_θ E_j(θ)) the coupling factor is
   κ = max_θ λ_max(E^½·M(θ)⁻¹·E^½) ≥ 1 (κ = 1 when M is diagonal), and the bound reported is
   B_j = r_crit,j · min_θ E_j / κ ≤ r_crit,j · min_θ M_jj: every eigenvalue condition holds
   on every sample, and M̄ = B is marginal at the configuration where κ is reached.
4. M̄_j = safety · B_j; the equivalent iPID gains follow from Table 1.
5. The lower edge. TDCIM and iPID (and, far lower, TDC) are also unstable when M̄/M is too
   *small* (the time-delay estimate gets too slow; e.g. TDCIM below M̄/M ≈ 0.041 at K_D = 20,
   K_P = 100, L = 1 ms: :func:`lowest_stable_ratio`). The slowest mode of M(θ)⁻¹M̄ must stay
   above it too; the M̄ along the same direction below which some sampled configuration has a
   mode under the lower edge is reported as ``lower_bound``. A workspace whose inertia spread
   is wider than the law's stable window has no M̄ that is stable everywhere on a pure
   inertia (friction and damping then carry the loop); ``feasible`` says whether the chosen
   M̄ is inside [lower_bound, bound].

With different gains per joint the decoupling is not exact; the per-joint r_crit then makes
the bound a (good) approximation, which the tests check by simulation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import qmc

from tdc_control.laws.gains import ipid_gains_from_tdcim
from tdc_control.params import joint_array, positive_float, positive_int
from tdc_control.stability import INERTIA_LAWS, critical_inertia_ratio, lowest_stable_ratio

Array = np.ndarray
MassMatrixFn = Callable[[Array], Array]


def workspace_samples(lower: Any, upper: Any, count: int) -> Array:
    """``count`` configurations spread over the box [lower, upper] (rad), shape (count, n).

    An unscrambled Halton sequence: the same samples every run. The first sample is the
    box's lower corner; the centre of the box is added as the last one.
    """
    count = positive_int('workspace', count)
    lo = np.asarray(lower, dtype=float).reshape(-1)
    hi = np.asarray(upper, dtype=float).reshape(-1)
    if lo.shape != hi.shape or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ValueError(f'joint ranges: lower {lo.tolist()!r}, upper {hi.tolist()!r} must be '
                         'finite and one per joint')
    if (hi < lo).any():
        raise ValueError(f'joint ranges: lower {lo.tolist()!r} must be <= upper '
                         f'{hi.tolist()!r}')
    unit = qmc.Halton(d=lo.size, scramble=False).random(max(count - 1, 1))[:count - 1]
    centre = np.full((1, lo.size), 0.5)
    return lo + np.vstack([unit, centre]) * (hi - lo)


def mass_matrices(mass_matrix: MassMatrixFn, samples: Array) -> Array:
    """M(θ) at each sample, shape (count, n, n); each must be symmetric positive definite."""
    matrices = np.array([np.asarray(mass_matrix(theta), dtype=float) for theta in samples])
    for theta, m in zip(samples, matrices):
        if not np.allclose(m, m.T, rtol=1e-9, atol=0.0) or np.linalg.eigvalsh(m)[0] <= 0:
            raise ValueError(f'mass matrix at θ = {theta.tolist()!r} is not symmetric '
                             'positive definite')
    return matrices


def modal_ratio_range(matrices: Array, scale: Array) -> tuple[float, float]:
    """(min, max) over samples of the eigenvalues of S^½·M⁻¹·S^½, S = diag(scale)."""
    root = np.sqrt(np.asarray(scale, dtype=float))
    values = np.array([np.linalg.eigvalsh(np.linalg.inv(m) * np.outer(root, root))
                       for m in matrices])
    return float(values.min()), float(values.max())


def coupling_factor(matrices: Array, scale: Array) -> tuple[float, int]:
    """κ = max over samples of λ_max(S^½·M⁻¹·S^½), S = diag(scale), and the sample's index."""
    root = np.sqrt(np.asarray(scale, dtype=float))
    worst, index = -math.inf, 0
    for k, m in enumerate(matrices):
        scaled = np.linalg.inv(m) * np.outer(root, root)
        value = float(np.linalg.eigvalsh(0.5 * (scaled + scaled.T))[-1])
        if value > worst:
            worst, index = value, k
    return worst, index


@dataclass(frozen=True)
class TuneResult:
    """M̄ chosen from a model (see the module docstring for the steps)."""

    law: str
    sample_period: float
    safety: float
    joint_names: tuple[str, ...]
    k_d: Array
    k_p: Array
    samples: Array               # (count, n) configurations (rad)
    diagonal_min: Array          # min_θ M_jj (kg·m²)
    diagonal_max: Array          # max_θ M_jj
    diagonal_argmin: Array       # (n, n): row j is the θ where M_jj is smallest
    effective_min: Array         # min_θ 1/(M⁻¹)_jj: the inertia with the other joints free
    critical_ratio: Array        # r_crit per joint (from its K_D, K_P)
    coupling: float              # κ ≥ 1
    coupling_configuration: Array  # the θ where κ is reached
    bound: Array                 # B_j = r_crit,j·min E_j / κ: the largest stable M̄_j
    m_bar: Array                 # safety·B
    lowest_ratio: Array          # r_low per joint: the lower edge of the stable window
    lower_bound: Array           # below this M̄ (same direction) some mode is under r_low

    @property
    def feasible(self) -> bool:
        """Whether M̄ is inside [lower_bound, bound] (stable on every sample, pure inertia)."""
        return bool(np.all(self.m_bar >= self.lower_bound)
                    and np.all(self.m_bar <= self.bound))

    def ipid_gains(self) -> tuple[Array, Array, Array]:
        """(K, T_D, T_I) equal to TDCIM with this M̄ (Table 1)."""
        return ipid_gains_from_tdcim(self.m_bar, self.k_d, self.k_p, self.sample_period)

    def worst_configuration(self) -> Array:
        """The sampled θ where the loop has the least margin (where κ is reached)."""
        return self.coupling_configuration

    def controller_params(self) -> dict[str, Any]:
        """Flat controller params (for ``dump_params_yaml``): law, gains, iPID gains."""
        k, t_d, t_i = self.ipid_gains()
        return {'law': self.law, 'joints': list(self.joint_names),
                'sample_period': self.sample_period, 'm_bar': self.m_bar,
                'k_d': self.k_d, 'k_p': self.k_p,
                'ipid.k': k, 'ipid.t_d': t_d, 'ipid.t_i': t_i}

    def summary(self) -> dict[str, Any]:
        return {'law': self.law, 'sample_period': self.sample_period, 'safety': self.safety,
                'joints': list(self.joint_names), 'samples': int(len(self.samples)),
                'diagonal_min': self.diagonal_min.tolist(),
                'diagonal_max': self.diagonal_max.tolist(),
                'effective_min': self.effective_min.tolist(),
                'critical_ratio': self.critical_ratio.tolist(),
                'coupling': self.coupling,
                'worst_configuration': self.coupling_configuration.tolist(),
                'bound': self.bound.tolist(), 'm_bar': self.m_bar.tolist(),
                'lowest_ratio': self.lowest_ratio.tolist(),
                'lower_bound': self.lower_bound.tolist(), 'feasible': self.feasible}


def tune_m_bar(mass_matrix: MassMatrixFn, lower: Any, upper: Any, joint_names: tuple[str, ...],
               law: str = 'tdcim', k_d: Any = 20.0, k_p: Any = 100.0,
               sample_period: float = 0.001, samples: int = 256,
               safety: float = 0.5) -> TuneResult:
    """Choose M̄ per joint for ``law`` over the sampled workspace (module docstring)."""
    n = len(joint_names)
    if law not in INERTIA_LAWS:
        raise ValueError(f'law: {law!r} is not one of {", ".join(INERTIA_LAWS)} (the laws '
                         'with an inertia estimate M̄)')
    safety = positive_float('safety', safety)
    if safety > 1.0:
        raise ValueError(f'safety: {safety!r} must be in (0, 1] (M̄ = safety·bound)')
    period = positive_float('sample_period', sample_period)
    gains_d = joint_array('k_d', k_d, n, positive=True)
    gains_p = joint_array('k_p', k_p, n, positive=True)
    points = workspace_samples(lower, upper, samples)
    matrices = mass_matrices(mass_matrix, points)
    diagonal = np.einsum('kjj->kj', matrices)
    lowest = diagonal.min(axis=0)
    ratio = np.array([critical_inertia_ratio(law, float(kd), float(kp), period)
                      for kd, kp in zip(gains_d, gains_p)])
    if not np.isfinite(ratio).all() or (ratio <= 0).any():
        raise ValueError(f'k_d, k_p: {gains_d.tolist()!r}, {gains_p.tolist()!r} at L = '
                         f'{period!r} s give critical ratios {ratio.tolist()!r}; no finite '
                         'stable M̄')
    effective = np.array([1.0 / np.diag(np.linalg.inv(m)) for m in matrices]).min(axis=0)
    kappa, worst = coupling_factor(matrices, effective)
    bound = ratio * effective / kappa
    # Lower edge: M̄ = c·r_crit·E has modes c·ν·r_crit with ν ∈ [ν_min, κ]; the slowest must
    # stay above r_low on every joint's scale (the largest r_low/r_crit, conservatively).
    low = np.array([lowest_stable_ratio(law, float(kd), float(kp), period, float(r))
                    for kd, kp, r in zip(gains_d, gains_p, ratio)])
    nu_min, _ = modal_ratio_range(matrices, effective)
    lower_bound = ratio * effective * float(np.max(low / ratio)) / nu_min
    return TuneResult(law, period, safety, tuple(joint_names), gains_d, gains_p, points,
                      lowest, diagonal.max(axis=0), points[diagonal.argmin(axis=0)],
                      effective, ratio, kappa, points[worst], bound, safety * bound, low,
                      lower_bound)
