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

    (:func:`delayed_zoh`, from matrix exponentials of [[A, B], [0, 0]]).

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
    of the commands for each ``tde_effort`` (:mod:`tdc_control.tde_model`): the law's own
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
    (:func:`stable_intervals`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from tdc_control.laws import FilteredTdc, IPid, Law, Tdc, Tdcim
from tdc_control.params import ConfigError, positive_float
from tdc_control.stability import STABILITY_TOLERANCE, stable_intervals
from tdc_control.tde_model import (
    describe_estimate,
    effective_tde_effort,
    estimate_lags,
    spec_fields,
)

Array = np.ndarray

_D = np.array([1.0, -1.0])          # D = 1 − q
_ONE = np.array([1.0])


def interval_containing(intervals: Sequence[tuple[float, float]], x: float
                        ) -> tuple[float, float] | None:
    for lo, hi in intervals:
        if lo <= x <= hi:
            return lo, hi
    return None


# ------------------------------------------------------------------ the plant
@dataclass(frozen=True)
class LinearPlant:
    """M·δθ̈ + D·δθ̇ + K·δθ = δτ about a pose at rest (SI; n × n matrices)."""

    mass: Array
    damping: Array
    stiffness: Array

    @property
    def n_joints(self) -> int:
        return int(self.mass.shape[0])

    def state_space(self) -> tuple[Array, Array]:
        """(A, B) for x = [δθ, δθ̇]."""
        n = self.n_joints
        inverse = np.linalg.inv(self.mass)
        a = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-inverse @ self.stiffness, -inverse @ self.damping]])
        return a, np.vstack([np.zeros((n, n)), inverse])


# The run-time parameter that is each plant model's payload.
PAYLOAD_PARAMS = {'arm_1dof': 'mass', 'arm_2link': 'payload', 'azimuth_stage': 'added_mass',
                  'mujoco': 'mujoco.payload_mass'}


def set_payload(plant: Any, payload: float) -> None:
    """Set the plant's payload (:data:`PAYLOAD_PARAMS`: kg, or kg·m² inertia for arm_1dof's
    point mass); a plant without one is a ValueError."""
    name = PAYLOAD_PARAMS.get(plant.model)
    if name is None or name not in plant.RUNTIME_PARAMS:
        raise ConfigError(f'--payload: model {plant.model!r} has no payload parameter')
    try:
        plant.set_runtime_params({name: float(payload)})
    except ValueError as exc:
        raise ConfigError(f'--payload {payload:g}: {exc}') from None


def joint_damping(plant: Any) -> Array:
    """Viscous joint damping (N·m·s/rad) per joint of a plant model, as a diagonal matrix."""
    model = plant.model
    if model == 'arm_1dof':
        return np.array([[plant.params.viscous_nm_s_rad]])
    if model == 'arm_2link':
        return np.diag(np.asarray(plant.params.viscous_nm_s_rad, dtype=float))
    if model == 'azimuth_stage':
        return np.array([[plant.params.damping / plant.params.torque_gain]])
    if model == 'mujoco':
        return np.diag(plant.joint_damping())
    raise ConfigError(f'model: {model!r} has no linear model for tdc analyze')


def mass_matrix_of(plant: Any, position: Array) -> Array:
    """M(θ) (kg·m², armature included) of a plant model; azimuth stage: J/(K_cm·K_T)."""
    model = plant.model
    if model == 'arm_1dof':
        return np.array([[plant.params.inertia_kg_m2]])
    if model == 'azimuth_stage':
        return np.array([[1.0 / plant.params.b]])
    mass_matrix = getattr(plant, 'mass_matrix', None)
    if mass_matrix is None:
        raise ConfigError(f'model: {model!r} has no mass matrix M(θ)')
    return np.asarray(mass_matrix(position), dtype=float)


def linearise(plant: Any, position: Any, step_rad: float = 1e-6) -> LinearPlant:
    """The plant at rest at ``position`` (rad): M(θ), the damping, K_g = ∂G/∂θ."""
    theta = np.asarray(position, dtype=float).reshape(-1)
    n = plant.n_joints
    if theta.shape != (n,) or not np.isfinite(theta).all():
        raise ConfigError(f'pose: {theta.tolist()!r} must be {n} finite joint angles (joints '
                          f'{", ".join(plant.joint_names)})')
    mass = mass_matrix_of(plant, theta)
    if plant.model == 'azimuth_stage':
        stiffness = np.array([[plant.params.stiffness / plant.params.torque_gain]])
    else:
        stiffness = np.empty((n, n))
        for j in range(n):
            dq = np.zeros(n)
            dq[j] = step_rad
            stiffness[:, j] = (plant.holding_effort(theta + dq)
                               - plant.holding_effort(theta - dq)) / (2.0 * step_rad)
        stiffness = 0.5 * (stiffness + stiffness.T)
    return LinearPlant(mass, joint_damping(plant), stiffness)


def small_expm(matrix: Array, terms: int = 14) -> Array:
    """e^X by scaling and squaring of a Taylor series (numpy only), for the small matrices
    here (≤ 3n × 3n, ‖X‖ ≲ 1). scipy.linalg.expm gives the same to ~1e-14 (tested) but goes
    through scipy's own BLAS, whose thread start-up costs milliseconds per call on a loaded
    host; the edge searches call this thousands of times."""
    norm = float(np.max(np.sum(np.abs(matrix), axis=1))) if matrix.size else 0.0
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    x = matrix / (2.0 ** squarings)
    result = np.eye(matrix.shape[0])
    term = np.eye(matrix.shape[0])
    for k in range(1, terms + 1):
        term = term @ x / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def delayed_zoh(a: Array, b: Array, period: float, latency: float
                ) -> tuple[Array, Array, Array, int, float]:
    """(Φ, Γ₀, Γ₁, m, d') of the module docstring: ZOH with the input split at the delay."""
    period = positive_float('sample_period', period)
    if not math.isfinite(latency) or latency < 0:
        raise ConfigError(f'latency: {latency!r} must be finite and >= 0 (s)')
    whole = int(math.floor(latency / period + 1e-12))
    frac = max(latency - whole * period, 0.0)
    if frac < 1e-12 * period:
        frac = 0.0
    ns, ni = a.shape[0], b.shape[1]

    def integral(h: float) -> tuple[Array, Array]:
        """(e^{Ah}, ∫₀ʰ e^{As} ds·B)."""
        block = np.zeros((ns + ni, ns + ni))
        block[:ns, :ns], block[:ns, ns:] = a, b
        e = small_expm(block * h)
        return e[:ns, :ns], e[:ns, ns:]

    phi, _ = integral(period)
    phi_rest, gamma0 = integral(period - frac)
    _, gamma_frac = integral(frac)
    return phi, gamma0, phi_rest @ gamma_frac, whole, frac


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


class _Layout:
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
    lay = _Layout(n, h_theta, h_v, h_u, h_tau)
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


# ------------------------------------------------------------------ windows and edges
# Scan grids (relative to the present value) for the edge searches.
_SCALE_GRID = np.geomspace(1e-3, 1e3, 61)
_LATENCY_PERIODS = np.linspace(0.0, 20.0, 81)


@dataclass(frozen=True)
class Window:
    """A stable interval of one parameter (others held): (lower, upper); 0.0 / inf: open.

    ``contains`` says whether the present value is inside; ``None`` bounds: no stable value
    on the scan."""

    value: float
    lower: float | None
    upper: float | None

    @property
    def exists(self) -> bool:
        return self.lower is not None and self.upper is not None

    @property
    def contains(self) -> bool:
        return self.exists and self.lower < self.value < self.upper  # type: ignore[operator]

    def side(self) -> str:
        """'inside', 'above' (beyond the upper edge), 'below' or 'none'."""
        if not self.exists:
            return 'none'
        if self.value >= self.upper:            # type: ignore[operator]
            return 'above'
        if self.value <= self.lower:            # type: ignore[operator]
            return 'below'
        return 'inside'

    def binding(self) -> str:
        """The nearer edge (in ratio): 'upper' or 'lower'."""
        if not self.exists:
            return 'none'
        lo, hi = self.lower or 0.0, self.upper or math.inf
        up = math.log(hi / self.value) if math.isfinite(hi) else math.inf
        down = math.log(self.value / lo) if lo > 0 else math.inf
        return 'upper' if up <= down else 'lower'


def _window(radius: Callable[[float], float], value: float, grid: Array) -> Window:
    intervals = stable_intervals(radius, np.unique(np.append(grid * value, value)))
    inside = interval_containing(intervals, value)
    if inside is not None:
        return Window(value, *inside)
    if not intervals:
        return Window(value, None, None)
    # Unstable now: the nearest stable interval (in ratio) tells which edge is crossed.
    def distance(iv: tuple[float, float]) -> float:
        lo, hi = iv
        return math.log(lo / value) if lo > value else math.log(value / hi)
    return Window(value, *min(intervals, key=distance))


def m_bar_window(loop: ClosedLoop, joint: int, held: Any = None) -> Window:
    """The M̄ window of ``joint`` with the other joints' M̄ held (at the law's M̄, or at
    ``held``); ``value`` is the law's M̄ of the joint."""
    base = loop.m_bar.copy() if held is None else np.asarray(held, dtype=float).copy()

    def radius(x: float) -> float:
        m = base.copy()
        m[joint] = x
        return loop.radius(m)
    window = _window(radius, float(base[joint]), _SCALE_GRID)
    return replace(window, value=float(loop.m_bar[joint]))


def scale_window(loop: ClosedLoop, m_bar: Any = None) -> Window:
    """The window of c for M̄ → c·M̄ (all joints at once); ``value`` is 1."""
    base = loop.m_bar if m_bar is None else np.asarray(m_bar, dtype=float)
    return _window(lambda c: loop.radius(c * base), 1.0, _SCALE_GRID)


def critical_latency(loop: ClosedLoop) -> float:
    """Smallest latency (s) at which the loop (at its M̄) is unstable; 0.0 if it is unstable
    without latency, inf if it is stable over 0…20·L."""
    period = loop.spec.law.sample_period

    def radius(d: float) -> float:
        return loop.with_latency(d).radius()
    if radius(0.0) >= 1.0 - STABILITY_TOLERANCE:
        return 0.0
    intervals = stable_intervals(radius, _LATENCY_PERIODS * period)
    return intervals[0][1] if intervals else 0.0


def edge_reason(loop: ClosedLoop, joint: int, edge: str, value: float) -> str:
    """Why the loop fails just beyond an edge, in words (from the pole that leaves)."""
    m = loop.m_bar.copy()
    m[joint] = value * (1.01 if edge == 'upper' else 0.99)
    pole = loop.dominant_pole(m)
    period = loop.spec.law.sample_period
    frequency = abs(math.atan2(pole.imag, pole.real)) / (2.0 * math.pi * period)
    if edge == 'upper':
        what = ('above it the time-delay estimate over-corrects: M̄ is too large for the '
                'inertia this joint moves with the others')
        what += (f' and the {loop.spec.latency * 1e3:.3g} ms latency' if loop.spec.latency > 0
                 else ' and one period of delay')
    else:
        what = ('below it the estimate is too weak for the inertia and the error dynamics '
                'lose their damping')
    return f'{what}; the loop then oscillates at {frequency:.4g} Hz'


# ------------------------------------------------------------------ disturbance tracking
def observability_gramian(f: Array, c: Array, doublings: int = 40) -> Array:
    """W = Σ_k (Fᵏ)ᵀ·CᵀC·Fᵏ of a stable F by doubling (W₂ₙ = Wₙ + (Fⁿ)ᵀWₙFⁿ): robust
    where the Kronecker form of the Lyapunov equation is ill-conditioned (poles near 1)."""
    gram = c.T @ c
    power = f.copy()
    for _ in range(doublings):
        step = power.T @ gram @ power
        gram = gram + step
        power = power @ power
        if not np.any(power):
            break
        if float(np.max(np.abs(step))) <= 1e-16 * float(np.max(np.abs(gram))):
            break
    return gram


def disturbance_cost(loop: ClosedLoop, m_bar: Any = None) -> float:
    """Predicted tracking: ∫|e|² dt (rad²·s per (N·m)²) after a unit step of disturbance
    torque on each joint in turn, summed over the joints (observability Gramian of the
    stable loop; inf if unstable). The disturbance is what the time-delay estimate exists to
    reject: friction, gravity, coupling and payload errors enter the loop as such a torque.
    """
    f = loop.matrix(m_bar)
    if spectral_radius(f) >= 1.0 - STABILITY_TOLERANCE:
        return math.inf
    n = loop.plant.n_joints
    size = f.shape[0]
    a, b = loop.plant.state_space()
    gamma = delayed_zoh(a, b, loop.spec.law.sample_period, 0.0)[1]
    # A constant disturbance torque w enters the plant as Γ·w each period.
    inject = np.zeros((size, n))
    inject[:2 * n, :] = gamma
    c = np.zeros((n, size))
    c[:, :n] = np.eye(n)
    steady = np.linalg.solve(np.eye(size) - f, inject)       # X_ss per unit w
    gram = observability_gramian(f, c)
    # e(k) − e_ss = −C·F^k·X_ss from X(0) = 0; e_ss = 0 for these laws (integral action).
    return float(np.trace(steady.T @ gram @ steady) * loop.spec.law.sample_period)


# ------------------------------------------------------------------ a whole analysis
@dataclass(frozen=True)
class PoseAnalysis:
    """The loop at one pose and payload."""

    pose: Array
    payload: float | None
    spectral_radius: float
    stable: bool
    windows: tuple[Window, ...]
    scale: Window
    critical_latency: float
    reasons: tuple[str, ...]
    mode_frequency_hz: float = math.nan
    mode_joints: Array = field(default_factory=lambda: np.zeros(0))
    held: Array = field(default_factory=lambda: np.zeros(0))

    def unstable_edge(self) -> str | None:
        """When unstable: 'upper' or 'lower' (which edge M̄ is beyond), else None."""
        if self.stable:
            return None
        side = self.scale.side()
        if side == 'above':
            return 'upper'
        if side == 'below':
            return 'lower'
        sides = [w.side() for w in self.windows]
        if 'above' in sides:
            return 'upper'
        if 'below' in sides:
            return 'lower'
        return 'none'

    def summary(self, joint_names: Sequence[str]) -> dict[str, Any]:
        windows = []
        for name, w, reason in zip(joint_names, self.windows, self.reasons):
            windows.append({'joint': name, 'm_bar': w.value, 'lower': w.lower, 'upper': w.upper,
                            'side': w.side(), 'binding': w.binding(), 'why': reason})
        return {'pose': self.pose.tolist(), 'payload': self.payload,
                'spectral_radius': self.spectral_radius, 'stable': self.stable,
                'dominant_mode': {'frequency_hz': self.mode_frequency_hz,
                                  'joint_motion': dict(zip(joint_names,
                                                           self.mode_joints.tolist()))},
                'unstable_edge': self.unstable_edge(),
                'scale_window': [self.scale.lower, self.scale.upper],
                'critical_latency_s': self.critical_latency,
                'windows_others_held_at': self.held.tolist(), 'windows': windows}


def _middle(window: Window) -> float:
    """A value well inside a window: the geometric mean of finite positive edges."""
    lower, upper = window.lower or 0.0, window.upper if window.upper is not None else math.inf
    if lower > 0 and math.isfinite(upper):
        return math.sqrt(lower * upper)
    return 2.0 * lower if lower > 0 else 0.5 * upper


def analyze_pose(loop: ClosedLoop, pose: Array, payload: float | None,
                 details: bool = True) -> PoseAnalysis:
    """ρ(F), stability, per-joint windows with reasons, the scale window, critical latency."""
    radius = loop.radius()
    stable = radius < 1.0 - STABILITY_TOLERANCE
    if not details:
        return PoseAnalysis(np.asarray(pose), payload, radius, stable, (),
                            Window(1.0, None, None), math.nan, ())
    scale = scale_window(loop)
    held = loop.m_bar
    if not stable and scale.exists:
        # Unstable: the per-joint windows with the others at the middle of the scale window
        # (a stable M̄ of the same shape), so each joint's edges still say where it must go.
        held = _middle(scale) * loop.m_bar
    windows = tuple(m_bar_window(loop, j, held) for j in range(loop.plant.n_joints))
    reasons = []
    for j, w in enumerate(windows):
        if not w.exists:
            reasons.append('no stable M̄ for this joint with the others held')
            continue
        edge = w.binding() if w.contains else ('upper' if w.side() == 'above' else 'lower')
        value = w.upper if edge == 'upper' else w.lower
        if value is None or not math.isfinite(value) or value <= 0:
            reasons.append(f'no finite {edge} edge on the scan')
        else:
            reasons.append(f'{edge} edge {value:.4g} binds: '
                           + edge_reason(loop, j, edge, value))
    pole, motion = loop.dominant_mode()
    frequency = abs(math.atan2(pole.imag, pole.real)) / (2.0 * math.pi
                                                          * loop.spec.law.sample_period)
    return PoseAnalysis(np.asarray(pose), payload, radius, stable, windows,
                        scale, critical_latency(loop), tuple(reasons),
                        frequency, motion, np.asarray(held, dtype=float))


def loop_spec_from_params(law: Law, params: Mapping[str, Any], latency: float | None
                          ) -> LoopSpec:
    """The LoopSpec of a built law, ``use_measured_effort`` from the controller params."""
    use = params.get('use_measured_effort', True)
    if not isinstance(use, bool):
        raise ConfigError(f'use_measured_effort: {use!r} must be true or false')
    # the law resolved the deprecated flag into its tde_effort: the loop passes the effort
    return LoopSpec(law_model(law), 0.0 if latency is None else float(latency), True,
                    **spec_fields(law))


# ------------------------------------------------------------------ a region and payloads
def pose_loops(plant: Any, spec: LoopSpec, poses: Array, payloads: Sequence[float | None]
               ) -> list[list[ClosedLoop]]:
    """ClosedLoop per payload (rows) and pose (columns) of a built plant model."""
    loops = []
    for payload in payloads:
        if payload is not None:
            set_payload(plant, payload)
        loops.append([ClosedLoop(linearise(plant, pose), spec) for pose in poses])
    return loops


@dataclass(frozen=True)
class RegionAnalysis:
    """The loop over poses × payloads: ρ everywhere, full figures at the nominal point (the
    first pose and payload) and at the worst (largest ρ)."""

    joint_names: tuple[str, ...]
    spec: LoopSpec
    poses: Array
    payloads: tuple[float | None, ...]
    radii: Array                       # (payloads, poses)
    nominal: PoseAnalysis
    worst: PoseAnalysis

    @property
    def stable(self) -> bool:
        return bool(np.all(self.radii < 1.0 - STABILITY_TOLERANCE))

    def summary(self) -> dict[str, Any]:
        names = self.joint_names
        out = self.nominal.summary(names)
        out.update({'law': self.spec.law.law, 'joints': list(names),
                    'sample_period': self.spec.law.sample_period,
                    'latency_s': self.spec.latency,
                    'use_measured_effort': self.spec.estimate == 'measured',
                    'tde_effort': self.spec.estimate,
                    'loop_delay_s': self.spec.loop_delay,
                    'm_bar_analysed': self.spec.law.m_bar.tolist()})
        out['region'] = {'poses': int(len(self.poses)),
                         'payloads': list(self.payloads),
                         'stable_everywhere': self.stable,
                         'max_spectral_radius': float(self.radii.max()),
                         'spectral_radius': self.radii.tolist(),
                         'worst': self.worst.summary(names)}
        return out


def analyze_region(plant: Any, spec: LoopSpec, poses: Array,
                   payloads: Sequence[float | None]) -> RegionAnalysis:
    """ρ over the region; windows, reasons and critical latency at the nominal and the worst
    pose and payload."""
    loops = pose_loops(plant, spec, poses, payloads)
    radii = np.array([[loop.radius() for loop in row] for row in loops])
    i, j = (int(v) for v in np.unravel_index(int(np.argmax(radii)), radii.shape))
    nominal = analyze_pose(loops[0][0], poses[0], payloads[0])
    worst = nominal if (i, j) == (0, 0) else analyze_pose(loops[i][j], poses[j], payloads[i])
    return RegionAnalysis(tuple(plant.joint_names), spec, np.asarray(poses),
                          tuple(payloads), radii, nominal, worst)


def plot_region(result: RegionAnalysis, path: str) -> None:
    """ρ(F) over the region's poses, one line per payload, the worst marked (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    for payload, row in zip(result.payloads, result.radii):
        label = 'payload as configured' if payload is None else f'payload {payload:g}'
        ax.plot(np.arange(len(row)), row, '.-', label=label)
    ax.axhline(1.0, color='r', linewidth=1.0)
    i, j = np.unravel_index(int(np.argmax(result.radii)), result.radii.shape)
    ax.plot([j], [result.radii[i, j]], 'rx', markersize=10, label='worst')
    ax.set_xlabel('pose (sample index)')
    ax.set_ylabel('spectral radius ρ(F)')
    spec = result.spec
    ax.set_title(f'{spec.law.law}, L = {spec.law.sample_period * 1e3:g} ms, latency '
                 f'{spec.latency * 1e3:g} ms, '
                 f'τ̃(k−1) = {describe_estimate(spec.estimate, spec.loop_delay)}')
    ax.grid(True)
    ax.legend(fontsize='small')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
