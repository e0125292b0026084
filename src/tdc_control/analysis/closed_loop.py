"""The linearised discrete closed loop of a law on an n-joint plant, as one state matrix.

Pure (numpy, scipy; no ROS). Paper 000's laws (TDC eq. 5, TDCIM eq. 13, iPID eq. 32) and
paper 001's filtered TDC (eqs. 9–11) on the plant frozen at a pose q₀, at rest:

Plant
    M(q₀)·δθ̈ + D·δθ̇ + K_g·δθ = δτ, with M the full mass matrix (armature included:
    ``mj_fullM`` for MuJoCo models, the closed form for arm_2link and arm_1dof), D the joint
    damping (viscous friction; MuJoCo's ``dof_damping``) and K_g = ∂G/∂θ the gravity
    stiffness (central differences of the holding effort). Coulomb friction and saturation
    are not in a linear model: friction can only help the real loop (it adds dissipation),
    saturation turns an unstable mode into a bounded chatter between the limits.

Transport latency, modelled exactly (no Padé, no finer grid)
    The command τ(k) computed from the sample at t = kL reaches the plant at kL + d, with
    d = m·L + d' (0 ≤ d' < L) and is held until the next one arrives. Over the period
    [kL, (k+1)L) the plant sees τ(k − m − 1) for d' and τ(k − m) for L − d', so the exact
    discretisation is the ZOH with the input split at the delay instant (Franklin, Powell &
    Workman's fractional delay, the state-space form of the modified z-transform):

        x(k+1) = Φ·x(k) + Γ₀·τ(k − m) + Γ₁·τ(k − m − 1),
        Φ = e^{AL},  Γ₀ = ∫₀^{L−d'} e^{As} ds·B,  Γ₁ = e^{A(L−d')}·∫₀^{d'} e^{As} ds·B

    (:func:`~tdc_control.analysis.linear_plant.delayed_zoh`, from matrix exponentials of
    [[A, B], [0, 0]]).

Law
    Every law here is incremental, τ(k) = Σ_i p_i·ũ(k − i) + v(k), with ũ(k) the effort the
    law takes as τ(k − 1) and v a linear filter of the measured θ, per joint (diagonal gains,
    so joint j's law sees only θ_j; the joints couple through M(q₀)). With θ_d = 0 and q the
    backward shift, D = 1 − q, P_D = D²/L² + K_D·D/L + K_P:

        TDC   000-(5):   v = −M̄·P_D·θ
        TDCIM 000-(13):  D·v = −M̄·(1 + D)·P_D·θ                      (θ_δ of eq. 17 = −θ/D)
        iPID  000-(32):  D·v = −K·(1 + D)·(T_D·D² + L·D + L²/T_I)·θ    (e* = −(1 + D)·θ)
        filtered TDC 001-(9)–(11), tde_loop: v = −D·(K_p + K_d·D/L)·θ − (a_f1/b̂)·(D²/L² +
            2ζ_rω_r·D/L + ω_r²)·θ; command placement: τ = (1 + a_f0)·ũ(k) − a_f0·ũ(k−1) +
            a_f1·(the same v with a_f1 → 1).

    ũ(k) is the effort the estimate takes as τ(k − 1), a fixed combination Σ w_i·τ(k − i)
    of the commands for each ``tde_effort`` (:mod:`tdc_control.analysis.tde_model`): the law's own
    previous output (``commanded``); the effort the plant reports for the period before the
    sample (``measured``: the real-time plant node and ``tdc sim`` with a latency report the
    period's mean applied effort, ũ(k) = (d'/L)·τ(k − m − 2) + (1 − d'/L)·τ(k − m − 1));
    the commands aligned with the law's ``loop_delay`` (``aligned``,
    :mod:`tdc_control.laws.tde_effort`). Without latency and loop delay all are τ(k − 1).
    The M̄ of the TDC laws scales v (iPID: K ∝ M̄ by Table 1); filtered TDC's inertia
    estimate is M̄ = 1/b̂.

State
    X(k) = [δθ(k), δθ̇(k), θ(k−1…k−h_θ), v(k−1…k−h_v), ũ(k−1…k−h_u), τ(k−1…k−h_τ)] and
    X(k+1) = F·X(k) (:func:`closed_loop_matrix`); the loop is stable iff the spectral
    radius ρ(F) < 1. The M̄ window of a joint (others held), the scale window (all M̄ × c),
    and the critical latency are edges ρ = 1 found by a scan and ``scipy.optimize.brentq``
    (:func:`~tdc_control.analysis.stability.stable_intervals`,
    :mod:`tdc_control.analysis.windows`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tdc_control.analysis.law_models import LawModel, law_model
from tdc_control.analysis.linear_plant import LinearPlant, delayed_zoh
from tdc_control.analysis.tde_model import (
    effective_tde_effort,
    estimate_lags,
    spec_fields,
)
from tdc_control.laws import Law
from tdc_control.params import ConfigError

Array = np.ndarray


# ------------------------------------------------------------------ the closed loop
@dataclass(frozen=True)
class LoopSpec:
    """What the closed loop depends on besides the pose: the law, the latency (s) and which
    effort the estimate uses."""

    law: LawModel
    latency: float = 0.0
    use_measured_effort: bool = True
    # the law's tde_effort and loop_delay (tdc_control.tde_model); None: from the flag above
    tde_effort: str | None = None
    loop_delay: float = 0.0

    @property
    def estimate(self) -> str:
        """The tde_effort the loop runs (:func:`tdc_control.tde_model.effective_tde_effort`)."""
        return effective_tde_effort(self.tde_effort, self.use_measured_effort)


class _StateIndex:
    """Index ranges of the blocks of X(k) (module docstring)."""

    def __init__(self, n: int, h_theta: int, h_v: int, h_u: int, h_tau: int) -> None:
        self.n = n
        self.sizes = {'x': 2 * n, 'theta': h_theta * n, 'v': h_v * n, 'u': h_u * n,
                      'tau': h_tau * n}
        self.start: dict[str, int] = {}
        offset = 0
        for name, size in self.sizes.items():
            self.start[name] = offset
            offset += size
        self.size = offset

    def block(self, name: str, lag: int = 0) -> slice:
        """Columns of the block's entry with lag ``lag`` (1-based for histories)."""
        if name == 'x':
            return slice(0, 2 * self.n)
        base = self.start[name] + (lag - 1) * self.n
        return slice(base, base + self.n)


def _assemble(plant: LinearPlant, spec: LoopSpec, law: LawModel,
              zoh: tuple[Array, Array, Array, int, float]) -> Array:
    """F of the module docstring for ``law`` (M̄ included) and a precomputed discretisation."""
    n = plant.n_joints
    period = law.sample_period
    phi, gamma0, gamma1, m, frac = zoh
    num = law.num_fixed.copy()
    width = max(num.shape[1], law.num_scaled.shape[1])
    num = np.pad(num, ((0, 0), (0, width - num.shape[1])))
    num += law.m_bar[:, None] * np.pad(law.num_scaled,
                                       ((0, 0), (0, width - law.num_scaled.shape[1])))
    den = law.den
    h_theta, h_v, h_u = width - 1, den.shape[1] - 1, law.effort_poly.shape[1] - 1
    lags = estimate_lags(spec.estimate, spec.loop_delay, period, m, frac)
    h_tau = max(m + 1, max(lag for lag, _ in lags), 1)
    lay = _StateIndex(n, h_theta, h_v, h_u, h_tau)
    size = lay.size

    def diag(values: Array) -> Array:
        return np.diag(values)

    # Rows (n × size) of the quantities at tick k as functions of X(k).
    theta_k = np.zeros((n, size))
    theta_k[:, lay.block('x')] = np.hstack([np.eye(n), np.zeros((n, n))])

    def theta_lag(i: int) -> Array:
        if i == 0:
            return theta_k
        row = np.zeros((n, size))
        row[:, lay.block('theta', i)] = np.eye(n)
        return row

    def lagged(name: str, i: int) -> Array:
        row = np.zeros((n, size))
        row[:, lay.block(name, i)] = np.eye(n)
        return row

    u_k = sum((weight * lagged('tau', lag) for lag, weight in lags), np.zeros((n, size)))
    v_k = sum((diag(num[:, i]) @ theta_lag(i) for i in range(width)), np.zeros((n, size)))
    for i in range(1, h_v + 1):
        v_k = v_k - diag(den[:, i] / den[:, 0]) @ lagged('v', i)
    tau_k = v_k + diag(law.effort_poly[:, 0]) @ u_k
    for i in range(1, h_u + 1):
        tau_k = tau_k + diag(law.effort_poly[:, i]) @ lagged('u', i)

    def tau_lag(i: int) -> Array:
        return tau_k if i == 0 else lagged('tau', i)

    f = np.zeros((size, size))
    f[lay.block('x'), :] = (phi @ np.eye(2 * n, size, lay.start['x'])
                            + gamma0 @ tau_lag(m) + gamma1 @ tau_lag(m + 1))

    def shift(name: str, depth: int, newest: Array) -> None:
        if depth == 0:
            return
        f[lay.block(name, 1), :] = newest
        for i in range(2, depth + 1):
            f[lay.block(name, i), :] = lagged(name, i - 1)

    shift('theta', h_theta, theta_k)
    shift('v', h_v, v_k)
    shift('u', h_u, u_k)
    shift('tau', h_tau, tau_k)
    return f


def spectral_radius(matrix: Array) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(matrix)))) if matrix.size else 0.0


class ClosedLoop:
    """The loop of one plant linearisation and one :class:`LoopSpec`; F is affine in M̄,
    F(M̄) = F₀ + Σ_j M̄_j·F_j, so the pieces are built once and each M̄ costs a sum."""

    def __init__(self, plant: LinearPlant, spec: LoopSpec) -> None:
        if spec.law.n_joints != plant.n_joints:
            raise ConfigError(f'joints: the law has {spec.law.n_joints}, the plant '
                              f'{plant.n_joints}')
        self.plant = plant
        self.spec = spec
        a, b = plant.state_space()
        self._zoh = delayed_zoh(a, b, spec.law.sample_period, spec.latency)
        self._nominal = _assemble(plant, spec, spec.law, self._zoh)
        self._parts: tuple[Array, list[Array]] | None = None

    @property
    def m_bar(self) -> Array:
        return self.spec.law.m_bar

    def matrix(self, m_bar: Any = None) -> Array:
        """F at the law's M̄, or at ``m_bar`` (per joint)."""
        if m_bar is None:
            return self._nominal
        if self._parts is None:
            n = self.plant.n_joints
            law = self.spec.law
            base = _assemble(self.plant, self.spec, law.with_m_bar(np.zeros(n)), self._zoh)
            parts = []
            for j in range(n):
                unit = np.zeros(n)
                unit[j] = 1.0
                parts.append(_assemble(self.plant, self.spec, law.with_m_bar(unit),
                                       self._zoh) - base)
            self._parts = (base, parts)
        base, parts = self._parts
        values = np.broadcast_to(np.asarray(m_bar, dtype=float), (len(parts),))
        return base + sum((v * p for v, p in zip(values, parts)), np.zeros_like(base))

    def radius(self, m_bar: Any = None) -> float:
        return spectral_radius(self.matrix(m_bar))

    def dominant_pole(self, m_bar: Any = None) -> complex:
        values = np.linalg.eigvals(self.matrix(m_bar))
        return complex(values[int(np.argmax(np.abs(values)))])

    def dominant_mode(self, m_bar: Any = None) -> tuple[complex, Array]:
        """The pole of largest modulus and how much each joint moves in its mode (|δθ_j|,
        normalised to a largest of 1)."""
        values, vectors = np.linalg.eig(self.matrix(m_bar))
        k = int(np.argmax(np.abs(values)))
        motion = np.abs(vectors[:self.plant.n_joints, k])
        peak = float(motion.max())
        return complex(values[k]), motion / peak if peak > 0 else motion

    def with_latency(self, latency: float) -> ClosedLoop:
        return ClosedLoop(self.plant, replace(self.spec, latency=latency))


def closed_loop_matrix(plant: LinearPlant, spec: LoopSpec, m_bar: Any = None) -> Array:
    """F with X(k+1) = F·X(k) for the loop of the module docstring (``m_bar`` overrides the
    law's per-joint M̄)."""
    return ClosedLoop(plant, spec).matrix(m_bar)


def loop_spec_from_params(law: Law, params: Mapping[str, Any], latency: float | None
                          ) -> LoopSpec:
    """The LoopSpec of a built law, ``use_measured_effort`` from the controller params."""
    use = params.get('use_measured_effort', True)
    if not isinstance(use, bool):
        raise ConfigError(f'use_measured_effort: {use!r} must be true or false')
    # the law resolved the deprecated flag into its tde_effort: the loop passes the effort
    return LoopSpec(law_model(law), 0.0 if latency is None else float(latency), True,
                    **spec_fields(law))
