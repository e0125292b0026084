"""Exact per-joint stick–slip friction for coupled n-joint dynamics M(θ)·θ̈ + V + G = τ − F.

Each joint i has viscous friction c_i·θ̇_i, Coulomb friction F_c,i·sgn θ̇_i and a static
(breakaway) level F_s,i ≥ F_c,i. This generalises the semi-implicit, set-valued (Moreau-style)
scheme of :mod:`tdc_plant_sim.arm_1dof` to coupled joints, with no regularising band.

One sub-step h, with the friction impulse λ implicit in the new velocity v⁺:

    (M + h·C)·v⁺ = M·v + h·(τ − V(θ, v) − G(θ)) − λ,   λ_i ∈ h·F_i·Sgn(v⁺_i),
    θ⁺ = θ + h·v⁺,

where Sgn is the set-valued sign (Sgn 0 = [−1, 1]). With A = M + h·C symmetric positive
definite, v⁺ is the unique minimiser of the strictly convex ½vᵀAv − bᵀv + Σ h·F_i·|v_i|,
whose optimality conditions are a small complementarity problem: which joints stick
(v⁺_i = 0, |λ_i| ≤ h·F_i) and which slide (λ_i = h·F_i·sgn v⁺_i). :func:`solve_friction_step`
enumerates the 3ⁿ stick / slide-forward / slide-backward sets (a warm-start guess first, the
previous sub-step's set; n ≤ 6 joints in practice) and returns the one that satisfies all
conditions, so sticking is exact (v⁺_i = 0.0, θ_i constant).

Static friction: a joint at rest at the start of the sub-step is held while the static
bound h·F_s,i suffices (first solve). Joints that break away then slide against the Coulomb
level F_c,i (second solve, with F_s kept only for the joints still held), which is exactly
the 1-DOF arm's rule; with one joint this reproduces :func:`arm_1dof_step` to round-off.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

# Per joint in a stick/slip set: 0 stuck, +1 / −1 sliding forward / backward, None free
# (a joint without Coulomb friction has no sign condition).
Pattern = tuple[int | None, ...]
Matrix = list[list[float]]
Vector = list[float]

# Relative slack for the complementarity checks: a set whose conditions fail by less than
# this (relative to the impulses involved) is accepted, so round-off at a stick/slip
# boundary never leaves the problem without a solution.
_SLACK = 1e-12


@dataclass(frozen=True)
class JointFriction:
    """Per-joint friction levels (SI): viscous c (N·m·s/rad), Coulomb F_c and static
    F_s ≥ F_c (N·m)."""

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    static: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.viscous)
        if len(self.coulomb) != n or len(self.static) != n:
            raise ValueError(f'friction: viscous {self.viscous!r}, coulomb {self.coulomb!r}, '
                             f'static {self.static!r} must have one value per joint')
        for name, values in (('viscous_friction', self.viscous),
                             ('coulomb_friction', self.coulomb),
                             ('static_friction', self.static)):
            for value in values:
                if not math.isfinite(value) or value < 0:
                    raise ValueError(f'{name}: {list(values)!r} must be finite and >= 0')
        for fc, fs in zip(self.coulomb, self.static):
            if fs < fc:
                raise ValueError(f'static_friction: {list(self.static)!r} must be >= '
                                 f'coulomb_friction ({list(self.coulomb)!r}) per joint')

    @property
    def n_joints(self) -> int:
        return len(self.viscous)


def _solve_spd(a: Matrix, b: Vector, idx: Sequence[int]) -> Vector:
    """Solve A[idx, idx]·x = b[idx] (A symmetric positive definite) by Cholesky, in plain
    Python: for the 2–6 joints here this is faster than a numpy call."""
    n = len(idx)
    if n == 2:                                   # the 2-link arm's case, by Cramer's rule
        i, j = idx
        a11, a12, a22 = a[i][i], a[i][j], a[j][j]
        det = a11 * a22 - a12 * a12
        if det <= 0.0:
            raise ValueError('mass matrix: not positive definite in the friction solve')
        return [(a22 * b[0] - a12 * b[1]) / det, (a11 * b[1] - a12 * b[0]) / det]
    low = [[0.0] * n for _ in range(n)]
    for i in range(n):
        ai = a[idx[i]]
        for j in range(i + 1):
            s = ai[idx[j]]
            li, lj = low[i], low[j]
            for k in range(j):
                s -= li[k] * lj[k]
            if i == j:
                if s <= 0.0:
                    raise ValueError('mass matrix: not positive definite in the friction '
                                     'solve')
                li[i] = math.sqrt(s)
            else:
                li[j] = s / lj[j]
    y = [0.0] * n
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= low[i][k] * y[k]
        y[i] = s / low[i][i]
    x = [0.0] * n
    for i in reversed(range(n)):
        s = y[i]
        for k in range(i + 1, n):
            s -= low[k][i] * x[k]
        x[i] = s / low[i][i]
    return x


def _try_pattern(a: Matrix, b: Vector, bound: Vector,
                 pattern: Pattern) -> tuple[float, Vector]:
    """Velocity for one stick/slip set and how far it violates the conditions (0: exact)."""
    n = len(b)
    moving = [i for i in range(n) if pattern[i] != 0]
    rhs = [b[i] - bound[i] * (pattern[i] or 0) for i in moving]
    v = [0.0] * n
    if moving:
        if len(moving) == 1:
            i = moving[0]
            v[i] = rhs[0] / a[i][i]
        else:
            for i, value in zip(moving, _solve_spd(a, rhs, moving)):
                v[i] = value
    violation = 0.0
    for i in range(n):
        s = pattern[i]
        if s is None:
            continue
        if s == 0:
            row = a[i]
            impulse = b[i] - sum(row[j] * v[j] for j in moving)
            excess = abs(impulse) - bound[i]
            if excess > _SLACK * (bound[i] + abs(b[i])):
                violation += excess
        elif s * v[i] <= 0.0:
            violation += -s * v[i] * a[i][i] + 1e-300     # wrong direction: not this set
    return violation, v


def _options(bound: Vector) -> list[tuple[int | None, ...]]:
    return [(None,) if bound_i == 0.0 else (0, 1, -1) for bound_i in bound]


def solve_friction_step(a: Matrix, b: Vector, bound: Vector,
                        guess: Pattern | None = None) -> tuple[Vector, Pattern]:
    """The v⁺ with A·v⁺ = b − λ, λ_i ∈ bound_i·Sgn(v⁺_i) (module docstring), and its set.

    ``a`` is A = M + h·C (SPD), ``b`` the momentum M·v + h·(τ − V − G), ``bound`` the
    friction impulse levels h·F_i ≥ 0. The guess (e.g. the previous sub-step's set) is tried
    first; then every set. The solution of the convex problem is unique, so the first set
    whose conditions hold is it; if round-off leaves none exact, the least violating one.
    """
    n = len(b)
    options = _options(bound)
    if guess is not None and len(guess) == n and all(g in o for g, o in zip(guess, options)):
        violation, v = _try_pattern(a, b, bound, guess)
        if violation == 0.0:
            return v, guess
    best: tuple[float, Vector, Pattern] | None = None
    for pattern in itertools.product(*options):
        if pattern == guess:
            continue
        violation, v = _try_pattern(a, b, bound, pattern)
        if violation == 0.0:
            return v, pattern
        if best is None or violation < best[0]:
            best = (violation, v, pattern)
    assert best is not None
    return best[1], best[2]


MassMatrixFn = Callable[[Vector], Matrix]
BiasFn = Callable[[Vector, Vector], Vector]


def friction_substeps(position: Vector, velocity: Vector, effort: Vector,
                      mass_matrix: MassMatrixFn, bias: BiasFn, friction: JointFriction,
                      duration_s: float, substeps: int) -> tuple[Vector, Vector]:
    """Advance (θ, θ̇) by ``duration_s`` in ``substeps`` semi-implicit sub-steps under a
    constant ``effort`` (zero-order hold) with exact stick–slip (module docstring).

    ``mass_matrix(θ)`` is M(θ) and ``bias(θ, θ̇)`` is V(θ, θ̇) + G(θ) (000-eq. 1).
    """
    n = len(position)
    h = duration_s / substeps
    theta = list(position)
    omega = list(velocity)
    hc = [h * c for c in friction.viscous]
    kinetic = [h * f for f in friction.coulomb]
    static = [h * f for f in friction.static]
    two_phase = any(fs > fc for fs, fc in zip(static, kinetic))
    pattern: Pattern | None = None
    for _ in range(substeps):
        m = mass_matrix(theta)
        drive = bias(theta, omega)
        b = [sum(m[i][j] * omega[j] for j in range(n)) + h * (effort[i] - drive[i])
             for i in range(n)]
        a = [list(row) for row in m]
        for i in range(n):
            a[i][i] += hc[i]
        # Joints at rest are held by static friction; moving ones meet the Coulomb level.
        at_rest = [w == 0.0 for w in omega]
        bound = [static[i] if at_rest[i] else kinetic[i] for i in range(n)]
        new, pattern = solve_friction_step(a, b, bound, pattern)
        if two_phase:
            broke = [i for i in range(n) if at_rest[i] and new[i] != 0.0
                     and static[i] > kinetic[i]]
            if broke:
                # Broken away: they slide against Coulomb friction (as the 1-DOF arm).
                for i in broke:
                    bound[i] = kinetic[i]
                new, pattern = solve_friction_step(a, b, bound, pattern)
        omega = new
        theta = [theta[i] + h * omega[i] for i in range(n)]
    return theta, omega
