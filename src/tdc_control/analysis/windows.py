"""Stability windows and edges of a closed loop (M-bar per joint, a common scale, the critical
latency) and its disturbance-tracking cost.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tdc_control.analysis.closed_loop import ClosedLoop, spectral_radius
from tdc_control.analysis.linear_plant import delayed_zoh
from tdc_control.analysis.stability import STABILITY_TOLERANCE, stable_intervals

Array = np.ndarray


def interval_containing(intervals: Sequence[tuple[float, float]], x: float
                        ) -> tuple[float, float] | None:
    for lo, hi in intervals:
        if lo <= x <= hi:
            return lo, hi
    return None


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
