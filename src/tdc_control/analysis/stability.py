"""Discrete stability analysis of the laws (pure: numpy + python-control, no ROS).

Paper 000 (TDC, TDCIM, iPID on a pure inertia)
-----------------------------------------------
The plant is the ZOH-discretised inertia M·θ̈ = τ,  G(z) = L²/(2M)·(z + 1)/(z − 1)²
(``control.c2d`` of 1/(M s²)). Each law is written as D_C(q)·τ = −N_C(q)·θ (+ reference
terms) with q = z⁻¹ and D = 1 − q, straight from its difference equation:

    TDC,   000-eq. (5):   D·τ   = −M̄·(D²/L² + K_D·D/L + K_P)·θ
    TDCIM, 000-eq. (13):  D²·τ  = −M̄·(D + 1)·(D²/L² + K_D·D/L + K_P)·θ      (with eq. 17–18)
    iPID,  000-eq. (32):  D²·τ  = −K·(T_D·D + L + L²/T_I·D⁻¹)·(D + 1)·D·θ    (e* = −(1 + D)·θ)

With Table 1 the iPID polynomial is the TDCIM one (the test checks it), so both share one
critical ratio. The closed-loop characteristic polynomial is den_G·D_C + num_G·N_C; it
depends on M̄ and M only through r = M̄/M. For small K_D·L and K_P·L² the TDC polynomial is
≈ (z − 1)²·(2z² + (r − 2)z + r), whose roots leave the unit circle at r = 2: M̄ must stay
below about twice the true inertia (:func:`critical_inertia_ratio` gives the exact bound).

Paper 001 (filtered TDC with state feedback on the azimuth stage)
-----------------------------------------------------------------
:func:`filtered_tdc_open_loop` builds the open loop G(z) of 001-eq. (14) from the block
diagram with python-control: the ZOH plant G_p(z) = c2d(b/(s² + 2ζ_nω_n s + ω_n²)), the
backward-difference estimators (D/L, D²/L²), the state feedback S = K_p + K_d·D/L closed
around the plant, the TDC bracket P = (1/b̂)·(D²/L² + 2ζ_rω_r·D/L + ω_r²) and the filter
F = a_f1/(1 − a_f0·z⁻¹) (eq. 10). The loop is broken at u_T, as in eq. (14):

    tde_loop:  G = P · F/(1 − F·z⁻¹) · G_p/(1 + S·G_p)     (F/(1 − F z⁻¹) = a_f1/D exactly)
    command:   G = P · (1/D) · F·G_p/(1 + F·S·G_p)          (filter on the command)

Without the filter (ω_c = ∞) F = 1. :func:`paper_open_loop` is the corrected closed form of
eqs. (12)–(14) (b₁ with sin β, c = b/ω_n², filter factor (z − 1)/a_f1; README); a test checks
that both agree. Closed-loop poles are those of G/(1 + G); the critical b̂ is the smallest
b̂ for which they all lie inside the unit circle.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tdc_control.analysis.choices import INERTIA_LAWS
from tdc_control.laws.filtered_tdc import FILTER_PLACEMENTS, filter_coefficients
from tdc_control.params import ConfigError, check_choice, positive_float

Array = np.ndarray

# A closed loop counts as stable when every pole is inside the unit circle by this margin
# (poles closer than this to |z| = 1 are marginal, e.g. r → 0).
STABILITY_TOLERANCE = 1e-9


# ------------------------------------------------------------------ stability edges, once
def stable_intervals(radius: Callable[[float], float], grid: Sequence[float] | Array,
                     threshold: float = 1.0 - STABILITY_TOLERANCE,
                     xtol_relative: float = 1e-10) -> list[tuple[float, float]]:
    """The intervals of ``grid``'s range where ``radius(x) < threshold`` (a spectral radius
    below 1: stable), each edge the root of radius − threshold by ``scipy.optimize.brentq``
    between the scan's neighbours that disagree (relative tolerance ``xtol_relative``).

    ``grid`` is increasing. An interval that reaches an end of the grid is open there and
    reported with 0.0 (lower end) or ``inf`` (upper end) as that edge.
    """
    points = [float(x) for x in grid]
    values = [radius(x) - threshold for x in points]

    def edge(i: int) -> float:
        lo, hi = points[i], points[i + 1]
        if not (math.isfinite(values[i]) and math.isfinite(values[i + 1])):
            return lo if values[i] < 0 else hi
        from scipy.optimize import brentq
        return float(brentq(lambda x: radius(x) - threshold, lo, hi,
                            xtol=xtol_relative * abs(hi) + 1e-300,
                            rtol=4.0 * np.finfo(float).eps))

    intervals: list[tuple[float, float]] = []
    start: float | None = 0.0 if values[0] < 0 else None
    for i in range(len(points) - 1):
        now, following = values[i] < 0, values[i + 1] < 0
        if now and not following:
            intervals.append((points[i] if start is None else start, edge(i)))
            start = None
        elif following and not now:
            start = edge(i)
    if start is not None:
        intervals.append((start, math.inf))
    return intervals


# ------------------------------------------------------------------ polynomial helpers
def _q_poly(*coefficients: Sequence[float] | Array) -> Array:
    """Product of polynomials in q = z⁻¹, each given in ascending powers of q."""
    result = np.array([1.0])
    for c in coefficients:
        result = np.convolve(result, np.asarray(c, dtype=float))
    return result


def _q_sum(*polys: Array) -> Array:
    """Sum of polynomials in q (ascending powers), padded to the longest."""
    n = max(len(p) for p in polys)
    out = np.zeros(n)
    for p in polys:
        out[:len(p)] += p
    return out


_D = np.array([1.0, -1.0])      # D = 1 − q: the backward difference
_ONE = np.array([1.0])


def _q_to_z(num_q: Array, den_q: Array) -> tuple[Array, Array]:
    """N(q)/D(q) as descending-power polynomials in z (both multiplied by the same z^n)."""
    n = max(len(num_q), len(den_q))
    num = np.zeros(n)
    den = np.zeros(n)
    num[:len(num_q)] = num_q
    den[:len(den_q)] = den_q
    return num, den


def _spectral_radius(poly: Array) -> float:
    poly = np.trim_zeros(np.asarray(poly, dtype=float), 'f')
    roots = np.roots(poly)
    return float(np.max(np.abs(roots))) if roots.size else 0.0


# ------------------------------------------------------------------ paper 000
def inertia_plant(inertia: float, sample_period: float) -> Any:
    """ZOH discretisation of 1/(M s²) at period L (``control.c2d``)."""
    import control  # python-control (and scipy) load in a second: at first use
    inertia = positive_float('inertia', inertia)
    period = positive_float('sample_period', sample_period)
    return control.c2d(control.tf([1.0], [inertia, 0.0, 0.0]), period, method='zoh')


def inertia_controller_q(law: str, m_bar: float, k_d: float, k_p: float,
                         sample_period: float) -> tuple[Array, Array]:
    """(N_C, D_C) in ascending powers of q with D_C(q)·τ = −N_C(q)·θ (module docstring)."""
    law = check_choice('law', law, INERTIA_LAWS)
    m_bar = positive_float('m_bar', m_bar)
    period = positive_float('sample_period', sample_period)
    k_d = _non_negative('k_d', k_d)
    k_p = _non_negative('k_p', k_p)
    # Error dynamics D²/L² + K_D·D/L + K_P (the bracket of 000-eq. 5 acting on −θ).
    pd = _q_sum(_q_poly(_D, _D) / period**2, k_d * _D / period, k_p * _ONE)
    if law == 'tdc':
        return m_bar * pd, _D.copy()
    if law == 'tdcim':
        # θ_δ = (θ_d − θ)/D (eq. 17); θ̇_δ = e/L, θ̈_δ = D·e/L² (eq. 18); with θ_d = 0 the
        # bracket of eq. (13) plus the TDE's −θ̈(k−1) is −(1 + D)·(D²/L² + K_D D/L + K_P)/D·θ.
        return m_bar * _q_poly(_q_sum(_ONE, _D), pd), _q_poly(_D, _D)
    # iPID, eq. (32) incremental: D·τ = L·K·(T_D·D·e*/L + e* + L·Σe*/T_I), Σe* = e*/D,
    # gains by Table 1 (K = M̄K_D/L², T_D = 1/K_D, T_I = K_D/K_P; needs K_D, K_P > 0).
    if k_d <= 0 or k_p <= 0:
        raise ConfigError(f'k_d, k_p: {k_d!r}, {k_p!r}: iPID (Table 1) needs both > 0')
    gain, t_d, t_i = m_bar * k_d / period**2, 1.0 / k_d, k_d / k_p
    bracket = _q_sum(t_d * _q_poly(_D, _D), period * _D, period**2 / t_i * _ONE)
    return gain * _q_poly(_q_sum(_ONE, _D), bracket), _q_poly(_D, _D)


@functools.lru_cache(maxsize=64)
def _unit_inertia_polys(sample_period: float) -> tuple[Array, Array]:
    """(num, den) in z of the ZOH unit inertia (cached: the bound's scan reuses it)."""
    plant = inertia_plant(1.0, sample_period)
    return (np.asarray(plant.num[0][0], dtype=float), np.asarray(plant.den[0][0], dtype=float))


def inertia_characteristic_polynomial(law: str, inertia_ratio: float, k_d: float, k_p: float,
                                      sample_period: float) -> Array:
    """Closed-loop characteristic polynomial (descending z) of ``law`` on M = 1, M̄ = r."""
    ratio = positive_float('inertia_ratio', inertia_ratio)
    num_g, den_g = _unit_inertia_polys(positive_float('sample_period', sample_period))
    num_c, den_c = _q_to_z(*inertia_controller_q(law, ratio, k_d, k_p, sample_period))
    return np.polyadd(np.polymul(den_g, den_c), np.polymul(num_g, num_c))


def inertia_closed_loop_poles(law: str, m_bar: float, inertia: float, k_d: float, k_p: float,
                              sample_period: float) -> Array:
    """Closed-loop poles (z-plane) of ``law`` with estimate M̄ on the true inertia M.

    Poles at z = 0 that the z^n padding adds (pure delays of the history) are included.
    """
    ratio = positive_float('m_bar', m_bar) / positive_float('inertia', inertia)
    poly = inertia_characteristic_polynomial(law, ratio, k_d, k_p, sample_period)
    return np.roots(np.trim_zeros(poly, 'f'))


def _inertia_radius(law: str, ratio: float, k_d: float, k_p: float, period: float) -> float:
    return _spectral_radius(inertia_characteristic_polynomial(law, ratio, k_d, k_p, period))


def critical_inertia_ratio(law: str, k_d: float, k_p: float, sample_period: float) -> float:
    """Largest stable M̄/M for ``law`` in {'tdc', 'tdcim', 'ipid'} on a pure inertia.

    The stable window is r_low < M̄/M < r_crit, r_low from :func:`lowest_stable_ratio`
    (TDCIM/iPID have a real lower edge, 0.041 at K_D = 20, K_P = 100, L = 1 ms; TDC's is
    far lower; as M̄/M → 0 the poles go to z = 1). Found by a logarithmic scan from 10⁻³
    to 10⁴ and ``brentq`` on the first stable → unstable edge (:func:`stable_intervals`).
    Returns ``inf`` if the loop stays stable over the scan and 0.0 if it is never stable.
    """
    law = check_choice('law', law, INERTIA_LAWS)
    period = positive_float('sample_period', sample_period)
    k_d = _non_negative('k_d', k_d)
    k_p = _non_negative('k_p', k_p)
    intervals = stable_intervals(
        lambda r: _inertia_radius(law, r, k_d, k_p, period), np.geomspace(1e-3, 1e4, 141))
    return intervals[0][1] if intervals else 0.0


def lowest_stable_ratio(law: str, k_d: float, k_p: float, sample_period: float,
                        critical: float | None = None) -> float:
    """Smallest stable M̄/M of ``law`` on a pure inertia (the lower edge of the window whose
    upper edge is :func:`~tdc_control.analysis.stability.critical_inertia_ratio`).

    Logarithmic scan from 10⁻⁶·r_crit up, then ``brentq`` (:func:`stable_intervals`); 0.0
    when the loop is stable down to the scan's start.
    """
    top = critical if critical is not None else critical_inertia_ratio(
        law, k_d, k_p, sample_period)
    intervals = stable_intervals(
        lambda r: _inertia_radius(law, r, k_d, k_p, sample_period),
        np.geomspace(1e-6 * top, 0.999 * top, 121))
    if not intervals:
        return top
    return intervals[0][0]


def _non_negative(name: str, value: Any) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name}: {value!r} is not a number') from None
    if not math.isfinite(number) or number < 0:
        raise ConfigError(f'{name}: {value!r} must be finite and >= 0')
    return number


@dataclass(frozen=True)
class InertiaAnalysis:
    """Paper-000 loop on a pure inertia: poles at the given M̄/M and the critical ratio."""

    law: str
    inertia_ratio: float
    poles: Array
    stable: bool
    critical_inertia_ratio: float


def analyze_inertia_loop(law: str, m_bar: float, inertia: float, k_d: float, k_p: float,
                         sample_period: float) -> InertiaAnalysis:
    """Poles and stability of ``law`` at M̄/M, and its critical ratio."""
    poles = inertia_closed_loop_poles(law, m_bar, inertia, k_d, k_p, sample_period)
    radius = float(np.max(np.abs(poles))) if poles.size else 0.0
    return InertiaAnalysis(law, m_bar / inertia, poles, radius < 1.0 - STABILITY_TOLERANCE,
                           critical_inertia_ratio(law, k_d, k_p, sample_period))


# ------------------------------------------------------------------ paper 001


@dataclass(frozen=True)
class FilteredTdcLoop:
    """Everything the filtered-TDC loop of paper 001 depends on (SI units, radians).

    Plant: b (rad/(V·s²)), ω_n (rad/s), ζ_n; law: b̂, ω_r, ζ_r, ω_c (rad/s; ∞ = no filter),
    K_p (V/rad), K_d (V·s/rad), L (s), filter placement.
    """

    b: float
    omega_n: float
    zeta_n: float
    b_hat: float
    omega_r: float
    zeta_r: float
    omega_c: float
    k_p: float
    k_d: float
    sample_period: float
    filter_placement: str = 'tde_loop'

    def __post_init__(self) -> None:
        for name in ('b', 'b_hat', 'omega_r', 'sample_period'):
            positive_float(name, getattr(self, name))
        for name in ('omega_n', 'zeta_n', 'zeta_r'):
            _non_negative(name, getattr(self, name))
        for name in ('k_p', 'k_d'):
            value = getattr(self, name)
            if isinstance(value, bool) or not math.isfinite(float(value)):
                raise ConfigError(f'{name}: {value!r} must be finite')
        if not (isinstance(self.omega_c, (int, float)) and self.omega_c > 0
                and not math.isnan(self.omega_c)):
            raise ConfigError(f'omega_c: {self.omega_c!r} must be > 0 (inf: no filter)')
        check_choice('filter_placement', self.filter_placement, FILTER_PLACEMENTS)

    @property
    def filter_coefficients(self) -> tuple[float, float]:
        """(a_f0, a_f1) of 001-eq. (10); (0, 1) without filter."""
        a_f0, a_f1 = filter_coefficients(np.array([self.omega_c]), self.sample_period)
        return float(a_f0[0]), float(a_f1[0])

    def with_(self, **changes: Any) -> FilteredTdcLoop:
        return replace(self, **changes)


def azimuth_plant_tf(b: float, omega_n: float, zeta_n: float, sample_period: float) -> Any:
    """G_p(z): ``control.c2d`` (ZOH) of b/(s² + 2ζ_nω_n·s + ω_n²), 001-eqs. (1), (12)."""
    import control  # python-control (and scipy) load in a second: at first use
    continuous = control.tf([b], [1.0, 2.0 * zeta_n * omega_n, omega_n**2])
    return control.c2d(continuous, sample_period, method='zoh')


def filtered_tdc_open_loop(loop: FilteredTdcLoop) -> Any:
    """G(z) of 001-eq. (14) from the block diagram (module docstring), minimal form."""
    import control  # python-control (and scipy) load in a second: at first use
    period = loop.sample_period
    plant = azimuth_plant_tf(loop.b, loop.omega_n, loop.zeta_n, period)
    delay = control.tf([1.0], [1.0, 0.0], period)                   # z⁻¹
    diff = control.tf([1.0, -1.0], [1.0, 0.0], period)               # D = 1 − z⁻¹
    state_feedback = loop.k_p + loop.k_d / period * diff              # eq. (11)
    bracket = (diff * diff / period**2 + 2.0 * loop.zeta_r * loop.omega_r / period * diff
               + loop.omega_r**2) / loop.b_hat                        # eq. (9)
    a_f0, a_f1 = loop.filter_coefficients
    filt = control.tf([a_f1, 0.0], [1.0, -a_f0], period)             # eq. (10)
    if loop.filter_placement == 'tde_loop':
        # u_T = F·(z⁻¹·u_T + Δ): the filter inside the time-delay estimate's recursion.
        tde = control.feedback(filt, delay, sign=1)
        inner = control.feedback(plant, state_feedback)
    else:
        # Unfiltered recursion u_T = z⁻¹·u_T + Δ; the filter acts on u_T + u_s.
        tde = control.feedback(control.tf([1.0], [1.0], period), delay, sign=1)
        inner = control.feedback(filt * plant, state_feedback)
    return (bracket * tde * inner).minreal(tol=1e-9)


def paper_open_loop(loop: FilteredTdcLoop) -> Any:
    """G(z) by the corrected closed form of 001-eqs. (12)–(14) (``tde_loop`` only).

    Eq. (12) with b₁ = 1 − e^(−α)cos β − (α/β)e^(−α)sin β (README: sin, not cos), eq. (13)
    with c = b/ω_n², eq. (14) with the filter factor (z − 1)/a_f1. Needs 0 < ζ_n < 1.
    """
    import control  # python-control (and scipy) load in a second: at first use
    if loop.filter_placement != 'tde_loop':
        raise ConfigError(f'filter_placement: {loop.filter_placement!r}: the closed form of '
                          'eq. (14) is for tde_loop')
    if loop.omega_n <= 0 or not 0 <= loop.zeta_n < 1:
        raise ConfigError(f'omega_n, zeta_n: {loop.omega_n!r}, {loop.zeta_n!r}: eq. (12) needs '
                          'ω_n > 0 and 0 ≤ ζ_n < 1')
    period = loop.sample_period
    alpha = loop.zeta_n * loop.omega_n * period
    beta = loop.omega_n * period * math.sqrt(1.0 - loop.zeta_n**2)
    e = math.exp(-alpha)
    a0 = e * e
    a1 = -2.0 * e * math.cos(beta)
    b1 = 1.0 - e * math.cos(beta) - alpha / beta * e * math.sin(beta)
    b2 = e * e + alpha / beta * e * math.sin(beta) - e * math.cos(beta)
    c = loop.b / loop.omega_n**2
    kd_l = loop.k_d / period
    a0p = -b2 * c * kd_l
    a1p = a0 + b2 * c * loop.k_p + b2 * c * kd_l - b1 * c * kd_l
    a2p = a1 + b1 * c * loop.k_p + b1 * c * kd_l
    _, a_f1 = loop.filter_coefficients
    wr, zr = loop.omega_r, loop.zeta_r
    # Bracket ω_r²z + (z − 1)²/(zL²) + 2ζ_rω_r(z − 1)/L over z: (ω_r²z² + …)/z.
    bracket = control.tf(np.polyadd(np.polyadd([wr**2 * period**2, 0.0, 0.0],
                                                [1.0, -2.0, 1.0]),
                                     2.0 * zr * wr * period * np.array([1.0, -1.0, 0.0])),
                         [period**2, 0.0], period)
    inner = control.tf([c * b1, c * b2, 0.0], [1.0, a2p, a1p, a0p], period)    # eq. (13)
    filt = control.tf([a_f1], [1.0, -1.0], period)                               # a_f1/(z−1)
    return (bracket * inner * filt / loop.b_hat).minreal(tol=1e-9)


@dataclass(frozen=True)
class LoopAnalysis:
    """Margins and poles of one filtered-TDC loop (gain margin in dB, phase margin in deg)."""

    b_hat: float
    gain_margin_db: float
    phase_margin_deg: float
    phase_crossover_rad_s: float
    gain_crossover_rad_s: float
    poles: Array
    stable: bool


def closed_loop_poles(open_loop: Any) -> Array:
    """Poles of G/(1 + G): the roots of den(G) + num(G)."""
    num = np.asarray(open_loop.num[0][0], dtype=float)
    den = np.asarray(open_loop.den[0][0], dtype=float)
    return np.roots(np.trim_zeros(np.polyadd(den, num), 'f'))


def analyze_filtered_tdc(loop: FilteredTdcLoop) -> LoopAnalysis:
    """Gain/phase margins (``control.stability_margins``) and closed-loop poles.

    Margins are those of the Nyquist curve of G(z) (001-eq. 14, Fig. 4); they are only
    meaningful when ``stable`` (the closed loop's poles are all inside the unit circle).
    """
    import control  # python-control (and scipy) load in a second: at first use
    g = filtered_tdc_open_loop(loop)
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(g)
    poles = closed_loop_poles(g)
    stable = bool(poles.size == 0 or np.max(np.abs(poles)) < 1.0 - STABILITY_TOLERANCE)
    gm_db = 20.0 * math.log10(gm) if gm is not None and np.isfinite(gm) and gm > 0 else (
        math.inf if gm is None or not np.isfinite(gm) else -math.inf)
    return LoopAnalysis(loop.b_hat, gm_db, float(pm), float(w_pc), float(w_gc), poles, stable)


def critical_b_hat(loop: FilteredTdcLoop) -> float:
    """Smallest b̂ (rad/(V·s²)) at which the loop is stable, all else as in ``loop``.

    G(z) is proportional to 1/b̂ (only the TDC bracket P holds b̂), so with G₁ the open loop
    at b̂ = 1 the closed-loop poles are the roots of den(G₁) + num(G₁)/b̂: one block-diagram
    build, then polynomial roots. Small b̂ means a large TDC gain b/b̂ and instability; the
    loop is stable from the critical b̂ up. Scanned from 10⁻³·b to 10³·b, edge by ``brentq``
    (:func:`stable_intervals`). NaN if no scanned b̂ is stable (or the largest is not); 0.0
    if the smallest scanned one already is.
    """
    g1 = filtered_tdc_open_loop(loop.with_(b_hat=1.0))
    num = np.asarray(g1.num[0][0], dtype=float)
    den = np.asarray(g1.den[0][0], dtype=float)

    def radius(b_hat: float) -> float:
        return _spectral_radius(np.polyadd(den, num / b_hat))

    intervals = stable_intervals(radius, loop.b * np.geomspace(1e-3, 1e3, 121))
    if not intervals or math.isfinite(intervals[-1][1]):
        return math.nan
    return intervals[-1][0]


def nyquist_points(open_loop: Any, points: int = 2000) -> Array:
    """G(e^{jωL}) for ω log-spaced from 10⁻² rad/s to the Nyquist frequency π/L."""
    period = float(open_loop.dt)
    omega = np.geomspace(1e-2, math.pi / period, points)
    return np.asarray(open_loop(np.exp(1j * omega * period))).reshape(-1)


def plot_nyquist(curves: Sequence[tuple[str, Any]], path: str,
                 limits: tuple[float, float] = (-3.0, 1.0)) -> None:
    """Nyquist curves like 001-Fig. 4 to a PNG (matplotlib, Agg backend).

    ``curves`` is a list of (label, G(z)); consecutive pairs share a colour (the same b̂
    without and with the filter: solid, dashed). The mirror image (ω < 0) is drawn thin.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    colours = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for i, (label, g) in enumerate(curves):
        values = nyquist_points(g)
        colour = colours[(i // 2) % len(colours)]
        style = '-' if i % 2 == 0 else '--'
        ax.plot(values.real, values.imag, style, color=colour, label=label)
        ax.plot(values.real, -values.imag, style, color=colour, linewidth=0.5, alpha=0.5)
    ax.plot([-1.0], [0.0], 'r+', markersize=12)
    ax.set_xlim(*limits)
    ax.set_ylim(*limits)
    ax.set_aspect('equal')
    ax.grid(True)
    ax.set_xlabel('Re G(e^{jωL})')
    ax.set_ylabel('Im G(e^{jωL})')
    ax.set_title('Nyquist plot of G(z), paper 001 eq. (14)')
    ax.legend(loc='lower left', fontsize='small')
    fig.savefig(path, dpi=120)
    plt.close(fig)
