"""Choosing M̄ from a model.

:func:`tune_loop` (``tdc tune``) works on the linearised coupled loop of
:mod:`tdc_control.analysis`: full M(q), joint damping, gravity stiffness, the transport
latency and the effort the estimate uses, over a region of poses and a payload range. It
returns a diagonal M̄ that is stable on every sample for every common scaling of M̄ within
the margin, with the best predicted disturbance tracking, or says that none exists and what
would make one exist (:class:`LoopTuneResult`).

:func:`tune_m_bar` below is the older bound on a pure inertia (no damping, no latency),
kept for scripts: sample the configuration space, bound M̄ by the law's stability ratio.

Paper 000's TDC family estimates the inertia by a constant diagonal M̄ (000-eq. 2); on a pure
inertia M the discrete loop is stable only for M̄/M below the critical ratio r_crit of the
law and gains (:func:`tdc_control.analysis.stability.critical_inertia_ratio`). A manipulator's M(θ)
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

from tdc_control.analysis.choices import INERTIA_LAWS
from tdc_control.analysis.closed_loop import LoopSpec
from tdc_control.analysis.law_models import law_model
from tdc_control.analysis.linear_plant import mass_matrix_of, set_payload
from tdc_control.analysis.pose import pose_loops
from tdc_control.analysis.region import box_samples as workspace_samples
from tdc_control.analysis.stability import STABILITY_TOLERANCE, stable_intervals
from tdc_control.analysis.tde_model import spec_fields
from tdc_control.analysis.windows import disturbance_cost
from tdc_control.laws import build_law
from tdc_control.laws.gains import ipid_gains_from_tdcim
from tdc_control.params import ConfigError, joint_array, positive_float

Array = np.ndarray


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
class LoopTuneResult:
    """A diagonal M̄ for the coupled loop over region × payloads × latency (or none).

    ``margin`` g: every M̄ × c with 1/(1 + g) ≤ c ≤ 1 + g is stable on every sample (an
    inertia model wrong by that factor either way, on all joints at once, still works).
    ``scale_window`` (c_low, c_high) is the stable range of c over all samples; ``bound`` =
    c_high·M̄ and ``lower_bound`` = c_low·M̄, reached at ``worst_configuration`` /
    ``lower_configuration``. ``cost`` is the predicted tracking (worst over the samples of
    :func:`tdc_control.analysis.windows.disturbance_cost`, rad²·s per (N·m)²).
    """

    law: str
    sample_period: float
    latency: float
    use_measured_effort: bool
    margin: float
    joint_names: tuple[str, ...]
    k_d: Array
    k_p: Array
    samples: Array
    payloads: tuple[float | None, ...]
    m_bar: Array | None
    scale_window: tuple[float, float]
    worst_configuration: Array
    worst_payload: float | None
    lower_configuration: Array
    cost: float
    diagonal_min: Array
    diagonal_max: Array
    coupling: float
    remedies: tuple[str, ...] = ()
    # the estimate tuned with (tdc_control.laws.tde_effort; '': from use_measured_effort)
    tde_effort: str = ''
    loop_delay: float = 0.0
    # why this estimate (tdc_control.analysis.tune_estimate), when tune chose it
    estimate_reasons: tuple[str, ...] = ()

    @property
    def feasible(self) -> bool:
        return self.m_bar is not None

    @property
    def bound(self) -> Array:
        return self.scale_window[1] * self._m_bar_or_nan()

    @property
    def lower_bound(self) -> Array:
        return self.scale_window[0] * self._m_bar_or_nan()

    def _m_bar_or_nan(self) -> Array:
        return self.m_bar if self.m_bar is not None else np.full(len(self.joint_names), np.nan)

    def controller_params(self) -> dict[str, Any]:
        """Flat controller params (for ``dump_params_yaml``): law, gains, iPID gains."""
        if self.m_bar is None:
            raise ValueError('tune: no stable diagonal M̄ was found (see the remedies)')
        k, t_d, t_i = ipid_gains_from_tdcim(self.m_bar, self.k_d, self.k_p, self.sample_period)
        estimate: dict[str, Any] = ({'use_measured_effort': self.use_measured_effort}
                                    if not self.tde_effort else
                                    {'tde_effort': self.tde_effort,
                                     'loop_delay': self.loop_delay})
        return {'law': self.law, 'joints': list(self.joint_names),
                'sample_period': self.sample_period, 'm_bar': self.m_bar,
                'k_d': self.k_d, 'k_p': self.k_p, **estimate,
                'ipid.k': k, 'ipid.t_d': t_d, 'ipid.t_i': t_i}

    def summary(self) -> dict[str, Any]:
        def listed(value: Array | None) -> Any:
            return None if value is None else np.asarray(value).tolist()
        return {'law': self.law, 'sample_period': self.sample_period,
                'latency_s': self.latency, 'use_measured_effort': self.use_measured_effort,
                'margin': self.margin, 'joints': list(self.joint_names),
                'k_d': self.k_d.tolist(), 'k_p': self.k_p.tolist(),
                'samples': int(len(self.samples)), 'payloads': list(self.payloads),
                'feasible': self.feasible, 'm_bar': listed(self.m_bar),
                'scale_window': list(self.scale_window),
                'bound': listed(self.bound), 'lower_bound': listed(self.lower_bound),
                'worst_configuration': self.worst_configuration.tolist(),
                'worst_payload': self.worst_payload,
                'lower_configuration': self.lower_configuration.tolist(),
                'predicted_cost': self.cost,
                'diagonal_min': self.diagonal_min.tolist(),
                'diagonal_max': self.diagonal_max.tolist(), 'coupling': self.coupling,
                'remedies': list(self.remedies),
                'tde_effort': self.tde_effort or ('measured' if self.use_measured_effort
                                                  else 'commanded'),
                'loop_delay_s': self.loop_delay,
                'estimate_reasons': list(self.estimate_reasons)}


class _Samples:
    """The closed loops of every pose × payload for one law (gains, L, latency)."""

    def __init__(self, loops: list[Any], poses: Array, payloads: list[float | None]) -> None:
        self.loops = loops            # flat, payload-major
        self.poses = poses
        self.payloads = payloads

    def where(self, index: int) -> tuple[Array, float | None]:
        return self.poses[index % len(self.poses)], self.payloads[index // len(self.poses)]

    def max_radius(self, m_bar: Array) -> tuple[float, int]:
        radii = [loop.radius(m_bar) for loop in self.loops]
        k = int(np.argmax(radii))
        return float(radii[k]), k

    def scale_window(self, m_bar: Array) -> tuple[float, float, int, int]:
        """(c_low, c_high, sample of c_low, sample of c_high): the common stable c."""
        grid = np.geomspace(1e-3, 1e3, 31)
        lows, highs = [], []
        for loop in self.loops:
            intervals = stable_intervals(lambda c: loop.radius(c * m_bar), grid,
                                         1.0 - STABILITY_TOLERANCE, 1e-6)
            inside = [iv for iv in intervals if iv[0] <= 1.0 <= iv[1]] or intervals
            if not inside:
                return math.nan, math.nan, 0, 0
            # The interval holding c = 1, else the widest.
            lo, hi = max(inside, key=lambda iv: math.log(min(iv[1], 1e300) / max(iv[0],
                                                                                  1e-300)))
            lows.append(lo)
            highs.append(hi)
        i_low, i_high = int(np.argmax(lows)), int(np.argmin(highs))
        return lows[i_low], highs[i_high], i_low, i_high

    def robust(self, m_bar: Array, margin: float) -> bool:
        """Stable on every sample at M̄/(1 + g), M̄ and M̄·(1 + g)."""
        for factor in (1.0 / (1.0 + margin), 1.0, 1.0 + margin):
            if self.max_radius(factor * m_bar)[0] >= 1.0 - STABILITY_TOLERANCE:
                return False
        return True

    def cost(self, m_bar: Array, subset: list[int]) -> float:
        return max(disturbance_cost(self.loops[k], m_bar) for k in subset)


def _loop_samples(plant: Any, law_params: dict[str, Any], poses: Array,
                  payloads: list[float | None], latency: float,
                  use_measured_effort: bool,
                  progress: Callable[[], None] | None = None) -> _Samples:
    law = build_law(law_params, plant.n_joints)
    spec = LoopSpec(law_model(law), latency, use_measured_effort, **spec_fields(law))
    if progress is None:
        rows = pose_loops(plant, spec, poses, payloads)
    else:                                       # pose by pose, telling ``progress`` each
        rows = []
        for pose in poses:
            rows.extend(pose_loops(plant, spec, pose[np.newaxis, :], payloads))
            progress()
    return _Samples([loop for row in rows for loop in row], poses, payloads)


def _search(samples: _Samples, directions: list[Array], margin: float,
            refine: bool) -> tuple[Array | None, float]:
    """The robust M̄ with the lowest predicted cost along ``directions`` (then joint by
    joint if ``refine``); (None, inf) if none is robust."""
    best: Array | None = None
    best_cost = math.inf
    subset = [0]
    for direction in directions:
        low, high, _, i_high = samples.scale_window(direction)
        if not (math.isfinite(low) and high > 0) or high / max(low, 1e-300) <= (1 + margin)**2:
            continue
        subset = sorted({0, i_high})
        c_min = max(low, 1e-300) * (1 + margin) * 1.001
        c_max = (high / (1 + margin) * 0.999) if math.isfinite(high) else c_min * 1e3
        for c in np.geomspace(c_min, c_max, 7):
            m_bar = c * direction
            if not samples.robust(m_bar, margin):
                continue
            cost = samples.cost(m_bar, subset)
            if cost < best_cost:
                best, best_cost = m_bar, cost
    if best is None or not refine:
        return best, best_cost
    for _ in range(2):
        improved = False
        for j in range(best.size):
            for factor in (1.3, 0.77):
                trial = best.copy()
                trial[j] *= factor
                if not samples.robust(trial, margin):
                    continue
                cost = samples.cost(trial, subset)
                if cost < best_cost * (1 - 1e-6):
                    best, best_cost, improved = trial, cost, True
        if not improved:
            break
    return best, best_cost


def tune_loop(plant: Any, law: str, k_d: Any, k_p: Any, sample_period: float, poses: Array,
              payloads: list[float | None], latency: float = 0.0,
              use_measured_effort: bool = True, margin: float = 0.3,
              gains: bool = False, remedies: bool = True,
              box: tuple[Array, Array] | None = None,
              progress: Callable[[], None] | None = None,
              estimate: tuple[str, float] | None = None) -> LoopTuneResult:
    """Choose a diagonal M̄ (and with ``gains`` a common bandwidth scaling of K_D, K_P) that
    keeps the linearised coupled loop stable with ``margin`` on every pose × payload at the
    latency, with the best predicted tracking among those (:class:`LoopTuneResult`).

    Search: along three directions (min over the samples of M_jj, of the inertia with the
    others free 1/(M⁻¹)_jj, and the mean M_jj), the common stable scale window is found and
    seven M̄ inside it (shrunk by the margin) are ranked by the predicted cost; the best is
    refined joint by joint (×1.3, ×0.77, kept while robust and better). When none is robust,
    ``remedies`` says what would make one exist: K_P (with K_D at the same damping ratio), L,
    the region (``box`` = centre, half-range; else the poses drawn towards their mean) or
    the latency, each lowered until one is. ``progress()`` (optional) is called after each
    pose analysed for each set of gains tried (not for the remedies). ``estimate``
    (tde_effort, loop_delay) sets the law's estimate (default: ``use_measured_effort``).
    """
    n = plant.n_joints
    if law not in INERTIA_LAWS:
        raise ConfigError(f'law: {law!r} is not one of {", ".join(INERTIA_LAWS)} (the laws '
                          'with an inertia estimate M̄)')
    margin = float(margin)
    if not math.isfinite(margin) or margin < 0:
        raise ConfigError(f'margin: {margin!r} must be >= 0')
    period = positive_float('sample_period', sample_period)
    gains_d = joint_array('k_d', k_d, n, positive=True)
    gains_p = joint_array('k_p', k_p, n, positive=True)
    matrices: list[Array] = []
    for payload in payloads:
        if payload is not None:
            set_payload(plant, payload)
        matrices.extend(mass_matrix_of(plant, q) for q in poses)
    stack = np.array(matrices)
    diagonal = np.einsum('kjj->kj', stack)
    effective = np.array([1.0 / np.diag(np.linalg.inv(m)) for m in stack])
    kappa, _ = coupling_factor(stack, effective.min(axis=0))
    directions = [diagonal.min(axis=0), effective.min(axis=0), diagonal.mean(axis=0)]
    analysed = 'tdcim' if law == 'ipid' else law      # iPID ≡ TDCIM by Table 1

    def attempt(kd: Array, kp: Array, period_s: float, where: Array, delay: float,
                refine: bool, tell: Callable[[], None] | None = None
                ) -> tuple[_Samples, Array | None, float]:
        params = {'law': analysed, 'sample_period': period_s, 'm_bar': np.ones(n),
                  'k_d': kd, 'k_p': kp}
        if estimate is not None:
            params.update(tde_effort=estimate[0], loop_delay=estimate[1])
        samples = _loop_samples(plant, params, where, payloads, delay, use_measured_effort,
                                tell)
        m_bar, cost = _search(samples, directions, margin, refine)
        return samples, m_bar, cost

    candidates = [(gains_d, gains_p)]
    if gains:
        candidates = [(gains_d * f, gains_p * f * f) for f in (2.0, 1.41, 1.0, 0.71, 0.5,
                                                              0.35, 0.25)]
    best: tuple[Array, Array, _Samples, Array | None, float] | None = None
    for kd, kp in candidates:
        samples, m_bar, cost = attempt(kd, kp, period, poses, latency, True, progress)
        if best is None or (m_bar is not None and cost < best[4]):
            best = (kd, kp, samples, m_bar, cost)
    assert best is not None
    kd, kp, samples, m_bar, cost = best
    found: list[str] = []
    if m_bar is None and remedies:
        found = _remedies(attempt, kd, kp, period, poses, latency, box)
    reference = m_bar if m_bar is not None else directions[1]
    low, high, i_low, i_high = samples.scale_window(reference)
    worst_pose, worst_payload = samples.where(i_high)
    return LoopTuneResult(law, period, latency, use_measured_effort, margin, tuple(
        plant.joint_names), kd, kp, poses, tuple(payloads), m_bar, (low, high), worst_pose,
        worst_payload, samples.where(i_low)[0], cost, diagonal.min(axis=0),
        diagonal.max(axis=0), float(kappa), tuple(found),
        '' if estimate is None else estimate[0], 0.0 if estimate is None else estimate[1])


def _remedies(attempt: Callable[..., tuple[Any, Array | None, float]], kd: Array, kp: Array,
              period: float, poses: Array, latency: float,
              box: tuple[Array, Array] | None) -> list[str]:
    """What makes a robust diagonal M̄ exist, each change alone, with numbers."""
    few = poses[np.unique(np.round(np.linspace(0, len(poses) - 1, min(len(poses), 12)))
                          .astype(int))]
    out: list[str] = []
    for f in (0.5, 0.25, 0.1, 0.05, 0.02):
        if attempt(kd * math.sqrt(f), kp * f, period, few, latency, False)[1] is not None:
            out.append(f'K_P × {f:g} = {np.round(kp * f, 4).tolist()} (K_D × {math.sqrt(f):.3g}'
                       f' = {np.round(kd * math.sqrt(f), 4).tolist()}, same damping ratio)')
            break
    else:
        out.append('no K_P down to 0.02× the given one')
    for f in (0.5, 0.25, 0.1):
        if attempt(kd, kp, period * f, few, latency, False)[1] is not None:
            out.append(f'L = {period * f:g} s (× {f:g})')
            break
    else:
        out.append(f'no L down to {period * 0.1:g} s')
    # A smaller region: the box shrunk about its centre, or (a reference's or a bag's poses)
    # the poses drawn towards their mean.
    centre = box[0] if box is not None else few.mean(axis=0)
    half = box[1] if box is not None else 0.5 * (few.max(axis=0) - few.min(axis=0))
    for f in (0.5, 0.25, 0.1, 0.0):
        if f == 0.0:
            shrunk = centre.reshape(1, -1)
        elif box is not None:
            shrunk = workspace_samples(centre - f * half, centre + f * half, len(few))
        else:
            shrunk = centre + f * (few - centre)
        if attempt(kd, kp, period, shrunk, latency, False)[1] is not None:
            out.append(f'a region ± {np.round(f * half, 4).tolist()} rad about '
                       f'{np.round(centre, 4).tolist()} (× {f:g})'
                       if f > 0 else f'only the region centre {np.round(centre, 4).tolist()}')
            break
    else:
        out.append('not even at the region centre')
    if latency > 0:
        for f in (0.5, 0.25, 0.0):
            if attempt(kd, kp, period, few, latency * f, False)[1] is not None:
                out.append(f'latency {latency * f * 1e3:g} ms (× {f:g})')
                break
        else:
            out.append('not even without latency')
    return out
