"""The 1-DOF manipulator of paper 000, section 4 (Fig. 6), with exact stick–slip friction.

A point mass m at the tip of a massless link of length l, θ measured from the horizontal
(the reading stated in shared/seeds/README.md; the paper does not say), joint friction
viscous c·θ̇ plus Coulomb F_c·sgn θ̇ with a static (breakaway) level F_s ≥ F_c:

    J·θ̈ = τ − m·g·l·cos θ − c·θ̇ − F,   J = m·l²,
    F = F_c·sgn θ̇ when moving; when stuck (θ̇ = 0) F balances the rest while it is ≤ F_s.

Integration: a fixed number of sub-steps h per control period, each semi-implicit in the
friction (friction as a set-valued sign, Moreau-style): with p = J·θ̇ + h·(τ − G(θ)),
    |p| ≤ h·F_c           → θ̇⁺ = 0 (the arm stops and sticks inside the step),
    otherwise             → θ̇⁺ = (p − h·F_c·sgn p) / (J + h·c),
and a stuck arm (θ̇ = 0) stays stuck while |τ − G(θ)| ≤ F_s. Then θ⁺ = θ + h·θ̇⁺. There is no
regularising band and no chattering: sticking is exact (θ̇ = 0.0, θ constant).
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np

from tdc_control.optional import NUMBA, MissingDependency, require
from tdc_control.params import ParamSpec, finite_float, positive_float, positive_int
from tdc_plant_sim.plant import Array, Measurement, Plant, joint_names_from

GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class Arm1DofParams:
    """Immutable physical parameters (SI units)."""

    mass_kg: float = 1.0
    length_m: float = 1.0
    gravity_m_s2: float = GRAVITY_M_S2
    viscous_nm_s_rad: float = 5.0
    coulomb_nm: float = 5.0
    static_nm: float | None = None  # None: equal to coulomb_nm
    substeps: int = 100

    def __post_init__(self) -> None:
        positive_float('mass', self.mass_kg)
        positive_float('length', self.length_m)
        finite_float('gravity', self.gravity_m_s2)
        for name, value in (('viscous_friction', self.viscous_nm_s_rad),
                            ('coulomb_friction', self.coulomb_nm)):
            if finite_float(name, value) < 0:
                raise ValueError(f'{name}: {value!r} must be >= 0')
        if self.static_nm is not None and finite_float(
                'static_friction', self.static_nm) < self.coulomb_nm:
            raise ValueError(f'static_friction: {self.static_nm!r} must be >= '
                             f'coulomb_friction ({self.coulomb_nm!r})')
        positive_int('substeps', self.substeps)

    @property
    def breakaway_nm(self) -> float:
        """F_s: the static friction level (F_c when not given)."""
        return self.coulomb_nm if self.static_nm is None else self.static_nm

    @property
    def inertia_kg_m2(self) -> float:
        return self.mass_kg * self.length_m ** 2

    @property
    def gravity_torque_nm(self) -> float:
        """m·g·l: the gravity torque amplitude (at θ = 0, the horizontal)."""
        return self.mass_kg * self.gravity_m_s2 * self.length_m


class Arm1DofState(NamedTuple):
    """θ (rad), θ̇ (rad/s) and the effort applied over the last step (N·m). (Immutable; a
    NamedTuple: made every period.)"""

    position_rad: float
    velocity_rad_s: float
    effort_nm: float


def arm_1dof_step(state: Arm1DofState, effort_nm: float, params: Arm1DofParams,
                  duration_s: float) -> Arm1DofState:
    """Advance the arm by ``duration_s`` under constant ``effort_nm`` (zero-order hold)."""
    theta, omega = compiled_substeps()(state.position_rad, state.velocity_rad_s, effort_nm,
                                       *substep_constants(params, duration_s))
    return Arm1DofState(theta, omega, effort_nm)


def substep_constants(params: Arm1DofParams, duration_s: float
                      ) -> tuple[float, float, float, float, float, float, int]:
    """The constant arguments of :func:`substeps` for a step of ``duration_s``."""
    h = duration_s / params.substeps
    inertia = params.inertia_kg_m2
    return (h, inertia, params.gravity_torque_nm, h * params.coulomb_nm, params.breakaway_nm,
            inertia + h * params.viscous_nm_s_rad, params.substeps)


def substeps(theta: float, omega: float, effort_nm: float, h: float, inertia: float,
             mgl: float, coulomb_impulse: float, static: float, damped_inertia: float,
             count: int) -> tuple[float, float]:
    """(θ, θ̇) after ``count`` sub-steps of ``h`` seconds (the module docstring's rule), on
    floats only: compiled as it stands by :func:`compiled_substeps`.

    ``mgl`` = m·g·l, ``coulomb_impulse`` = h·F_c, ``static`` = F_s, ``damped_inertia`` =
    J + h·c.
    """
    left = count
    while left:
        # At rest, static friction holds the arm while it can; held, nothing changes for the
        # rest of the period (θ, θ̇ = 0 and τ stay), so the sub-steps left are skipped.
        if omega == 0.0 and -static <= effort_nm - mgl * math.cos(theta) <= static:
            break
        # Moving (or breaking away): sub-steps until the period ends or the arm stops.
        stopped = False
        while left:
            left -= 1
            momentum = inertia * omega + h * (effort_nm - mgl * math.cos(theta))
            if momentum > coulomb_impulse:
                omega = (momentum - coulomb_impulse) / damped_inertia
            elif momentum < -coulomb_impulse:
                omega = (momentum + coulomb_impulse) / damped_inertia
            else:
                omega = 0.0                           # stops inside this sub-step
            theta += h * omega
            if omega == 0.0:
                stopped = True
                break
        if not stopped:
            break
    return theta, omega


# Runs shorter than this many steps are integrated in Python: numba's import and cache load
# (about 1 s) cost more than the compiled sub-steps save (~80 µs a step).
COMPILE_FROM_STEPS = 10_000


@functools.cache
def compiled_substeps() -> Callable[..., tuple[float, float]]:
    """:func:`substeps` compiled by numba (cached on disk next to this module, or in the
    user's cache): the same IEEE operations in the same order (no fast-math, and LLVM
    fuses no multiply-add it is not allowed to), the same libm ``cos``, so the same bits as
    the Python function (``.py_func``), 4–5× faster: the sub-step loop was the whole cost
    of the in-process paper run. Imported at the first step: a process that never steps the
    arm does not pay numba's import. Without numba (an optional dependency): the Python
    function itself (the same results, slower), said in one warning line."""
    try:
        numba = require(NUMBA)
    except MissingDependency as exc:
        logging.getLogger(__name__).warning('%s; stepping in Python (slower)', exc)
        return substeps
    compiled: Callable[..., tuple[float, float]]
    try:
        compiled = numba.njit(cache=True)(substeps)
    except RuntimeError:    # no writable cache next to the module nor in the user's home
        compiled = numba.njit(substeps)             # (a read-only install): compiled here
    return compiled


class Arm1Dof(Plant):
    """The section-4 arm as a :class:`Plant` (one joint)."""

    model = 'arm_1dof'
    SPECS = (
        ParamSpec('joints', ['joint1'], 'string_array', 'Joint name (one joint).',
                  read_only=True),
        ParamSpec('mass', 1.0, 'double', 'Point mass at the link tip m (kg).', gt=0.0),
        ParamSpec('length', 1.0, 'double', 'Link length l (m).', gt=0.0),
        ParamSpec('gravity', GRAVITY_M_S2, 'double', 'Gravity g (m/s²).'),
        ParamSpec('viscous_friction', 5.0, 'double', 'Viscous friction c (N·m·s/rad).',
                  min_value=0.0),
        ParamSpec('coulomb_friction', 5.0, 'double', 'Coulomb friction F_c (N·m).',
                  min_value=0.0),
        ParamSpec('static_friction', -1.0, 'double',
                  'Static (breakaway) friction F_s ≥ F_c (N·m); negative: equal to F_c.'),
        ParamSpec('substeps', 100, 'integer', 'Integrator sub-steps per control period.',
                  min_value=1, read_only=True),
        ParamSpec('initial_position', 0.0, 'double', 'θ(0) from the horizontal (rad).'),
    )
    RUNTIME_PARAMS = ('mass', 'viscous_friction', 'coulomb_friction', 'static_friction')

    def __init__(self, params: Arm1DofParams = Arm1DofParams(),
                 joint_names: tuple[str, ...] = ('joint1',), initial_position: float = 0.0
                 ) -> None:
        if len(joint_names) != 1:
            raise ValueError(f'joints: {list(joint_names)!r} must name exactly one joint '
                             'for model arm_1dof')
        self.params = params
        self.joint_names = tuple(joint_names)
        # compiled at the first step unless expect_steps chose (a short run stays in Python)
        self._substeps: Callable[..., tuple[float, float]] | None = None
        # ((params, period), substep_constants of them): kept while both stay
        self._constants: tuple[tuple[Arm1DofParams, float], tuple[Any, ...]] | None = None
        self.reset([initial_position])

    # params-file name → Arm1DofParams field
    _FIELDS = {'mass': 'mass_kg', 'length': 'length_m', 'gravity': 'gravity_m_s2',
               'viscous_friction': 'viscous_nm_s_rad', 'coulomb_friction': 'coulomb_nm',
               'static_friction': 'static_nm', 'substeps': 'substeps'}

    @classmethod
    def _physical(cls, params: Mapping[str, Any], base: Arm1DofParams) -> Arm1DofParams:
        changes: dict[str, Any] = {}
        for name, field in cls._FIELDS.items():
            if name not in params:
                continue
            value = params[name]
            if name == 'substeps':
                changes[field] = positive_int(name, value)
            elif name == 'static_friction' and value is not None and float(value) < 0:
                changes[field] = None
            else:
                changes[field] = None if value is None else finite_float(name, value)
        return replace(base, **changes)

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Arm1Dof:
        physical = cls._physical(params, Arm1DofParams())
        return cls(physical, joint_names_from(params, ('joint1',)),
                   finite_float('initial_position', params.get('initial_position', 0.0)))

    def set_runtime_params(self, params: Mapping[str, Any]) -> None:
        super().set_runtime_params(params)
        self.params = self._physical(params, self.params)

    def expect_steps(self, count: int | None) -> None:
        """Below ``COMPILE_FROM_STEPS`` steps the Python sub-steps (the same bits, ~80 µs a
        step) finish before numba would have loaded its compiled one (about a second);
        otherwise, or open-ended, compiled now rather than at the first step."""
        short = count is not None and count < COMPILE_FROM_STEPS
        self._substeps = substeps if short else compiled_substeps()

    def reset(self, position: Any) -> None:
        theta = finite_float('position', np.asarray(position, dtype=float).reshape(-1)[0])
        self.state = Arm1DofState(theta, 0.0, float(self.holding_effort([theta])[0]))

    def holding_effort(self, position: Any) -> Array:
        theta = float(np.asarray(position, dtype=float).reshape(-1)[0])
        return np.array([self.params.gravity_torque_nm * math.cos(theta)])

    def step(self, effort: Any, duration: float) -> None:
        try:
            value = float(effort[0])            # the usual: an array (or list) of one
        except (TypeError, IndexError, KeyError):
            value = float(np.asarray(effort, dtype=float).reshape(-1)[0])
        if not math.isfinite(value):
            raise ValueError(f'effort: {value!r} must be finite')
        # arm_1dof_step, its constants computed once per parameters and period
        key, cached = (self.params, duration), self._constants
        if cached is None or cached[0] != key:
            cached = self._constants = (key, substep_constants(*key))
        state = self.state
        if self._substeps is None:
            self._substeps = compiled_substeps()
        theta, omega = self._substeps(state.position_rad, state.velocity_rad_s, value,
                                      *cached[1])
        self.state = Arm1DofState(theta, omega, value)

    def warm_up(self, duration_s: float) -> None:
        """Call the compiled kernel once with the argument types :meth:`step` passes (the
        result dropped): numba loads or compiles it at its first call."""
        state = self.state
        if self._substeps is None:
            self._substeps = compiled_substeps()
        self._substeps(float(state.position_rad), float(state.velocity_rad_s),
                       float(state.effort_nm), *substep_constants(self.params, duration_s))

    def measure(self) -> Measurement:
        s = self.state
        # One array and three views of it: a third of the cost of three arrays.
        values = np.array((s.position_rad, s.velocity_rad_s, s.effort_nm))
        return Measurement(values[0:1], values[1:2], values[2:3])
