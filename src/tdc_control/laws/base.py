"""Pieces every discrete control law shares: sample history, saturation, internals.

A law is a pure class for n joints (no ROS import): ``reset()`` initialises its history from
the present state, ``step()`` takes one sample (reference θ_d(k), measured θ(k)) and returns
the effort τ(k) to apply over the next period L. Incremental laws (TDC, TDCIM, iPID, filtered
TDC) add to the effort *actually applied* at k−1, so they never wind up under saturation:
the caller may pass ``applied_effort`` (the effort the drive reports), otherwise the law's own
clamped output is used.

Switching laws or gains at run time keeps the loop bumpless: ``history()`` exports the
common state (last two positions and references, the last applied effort and the last step
of it, the accumulated Σe* that TDCIM and iPID share) and ``restore()`` starts another law
from it. A law of another family (not TDCIM ↔ iPID, which compute the same τ) starts under a
slew limit: its first steps are no larger than the step the loop was making, doubling per
tick, so its first commands start from the applied effort instead of jumping (the limit and
the saturation: :mod:`tdc_control.laws.limits`).

Speed without a second copy of any equation: each law writes its sample update once, as a
*kernel* — a function of per-joint values that is pure arithmetic, so it runs on floats (one
joint) and on numpy arrays (all joints) alike, with the same operations in the same order and
therefore the same bits. Up to ``SCALAR_MAX_JOINTS`` joints the kernel is mapped over the
joints on Python floats (numpy's per-call overhead, about a microsecond per operation on tiny
arrays, would be most of the step); above it, it is called once on arrays. The per-joint state
is stored in the representation of the path (lists of floats, or arrays) and reads as arrays
everywhere else (:class:`JointVector`); inputs are checked and converted to it by
:class:`~tdc_control.laws.vectors.PathVectors`.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, overload

import numpy as np

from tdc_control.laws.limits import Saturation, SlewLimit
from tdc_control.laws.tde_effort import (
    TDE_EFFORT_SPEC,
    TdeEffort,
    older_commands,
    with_resolved_tde_effort,
)
from tdc_control.laws.vectors import Array, PathVectors, Values, reject_non_finite
from tdc_control.params import ConfigError, ParamSpec, spec_array

# Up to this many joints the kernels run on Python floats (measured: bench/bench_laws.py).
SCALAR_MAX_JOINTS = 8

COMMON_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('sample_period', 0.001, 'double',
              'Control period L in seconds; also the time delay of the estimate. Fixed while the '
              'loop runs (every stamp check and difference quotient is built on it).',
              ge=1e-6, le=1.0, read_only=True),
    ParamSpec('effort_limit', [float('inf')], 'double_array',
              'Per-joint effort saturation |τ| ≤ limit (N·m, or V for the azimuth stage); '
              'length 1 broadcasts. The time-delay estimate uses the clamped effort.',
              gt=0.0, finite=False, per_joint=1),
)

SAMPLE_PERIOD_SPEC, EFFORT_LIMIT_SPEC = COMMON_SPECS


@dataclass
class LawHistory:
    """State a law hands to its successor so that a switch is bumpless.

    ``error_star_sum`` is Σ_{j≤k−1} e*(j), the state TDCIM (as θ_δ − θ) and iPID share;
    ``extra`` holds law-specific state, reused only by a law of the same kind.
    """

    law: str
    position_prev: Array
    position_prev2: Array
    reference_prev: Array
    reference_prev2: Array
    effort_prev: Array
    error_star_sum: Array | None = None
    extra: dict[str, Array] = field(default_factory=dict)
    # |τ(k−1) − τ(k−2)| per joint: how fast the effort was moving when the law handed over
    # (the start of a successor's slew limit, see Law.restore); None: not known.
    effort_step: Array | None = None
    family: str = ''                  # Law.family of the law that exported it
    # the law's commands u(k−2), u(k−3), u(k−4) (rows), for an aligned estimate (None: not
    # known, taken as effort_prev)
    recent_commands: Array | None = None


@dataclass(frozen=True)
class LawInternals:
    """What a law computed at the last sample, per joint (for state topics and plots)."""

    reference: Array
    position: Array
    error: Array
    error_star: Array
    time_delay_estimate: Array
    effort_unsaturated: Array
    effort: Array


@dataclass(slots=True)
class LastSample:
    """What the last sample computed, in the hot path's representation (see
    :class:`Values`); read through :attr:`Law.internals` and the properties."""

    reference: Values
    position: Values
    position_prev: Values
    time_delay_estimate: Values
    effort_unsaturated: Values
    effort: Values

    def internals(self) -> LawInternals:
        """As arrays: the reference, position, e, e*, Ĥ, unsaturated and applied effort."""
        theta_d, theta, theta_prev, tde, raw, effort = (np.array(v, dtype=float) for v in (
            self.reference, self.position, self.position_prev, self.time_delay_estimate,
            self.effort_unsaturated, self.effort))
        return LawInternals(theta_d, theta, theta_d - theta, error_star(theta_d, theta,
                                                                        theta_prev),
                            tde, raw, effort)


class JointVector:
    """A per-joint state vector of a law: an array to whoever reads or sets it (reset,
    history, restore), stored as the hot path works on it (``<name>_v``: a list of floats on
    the scalar path, an array otherwise)."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.slot = name + '_v'

    @overload
    def __get__(self, law: None, owner: type) -> JointVector: ...
    @overload
    def __get__(self, law: Law, owner: type) -> Array: ...

    def __get__(self, law: Law | None, owner: type) -> JointVector | Array:
        if law is None:
            return self
        return np.array(getattr(law, self.slot), dtype=float)

    def __set__(self, law: Law, value: Any) -> None:
        array = np.array(value, dtype=float)
        setattr(law, self.slot, array.tolist() if law._scalar else array)


def error_star(theta_d: Values, theta: Values, theta_prev: Values) -> Values:
    """e*(k) = θ_d(k) − θ*(k), θ*(k) = 2θ(k) − θ(k−1): 000-eqs. (26) and (28)."""
    return theta_d - 2.0 * theta + theta_prev


def acceleration_prev(theta: Values, theta1: Values, theta2: Values, inv_l2: Values) -> Values:
    """θ̈(k−1) = (θ(k) − 2θ(k−1) + θ(k−2)) / L², the central difference of 000-eq. (14)."""
    return (theta - 2.0 * theta1 + theta2) * inv_l2


def velocity(theta: Values, theta1: Values, inv_l: Values) -> Values:
    """θ̇(k) = (θ(k) − θ(k−1)) / L, the backward difference of 000-eq. (15)."""
    return (theta - theta1) * inv_l


def check_coefficients(fields: str, **coefficients: Array) -> None:
    """Constants derived from the gains must be finite: a combination each rule accepts
    can still overflow double precision (``ipid.k = 1e300`` with ``ipid.t_i = 1e-12``
    gives L²·K/T_I = inf); refused naming the fields instead of a non-finite τ later."""
    for name, value in coefficients.items():
        if not np.all(np.isfinite(value)):
            raise ConfigError(f'{fields}: gives {name} = {np.asarray(value).tolist()!r}; '
                              'expected finite (values too small or large for double '
                              'precision)')


class Law(abc.ABC):
    """Base class of the discrete laws; see the module docstring for the contract."""

    name: ClassVar[str]
    SPECS: ClassVar[tuple[ParamSpec, ...]]
    # Laws of one family compute the same τ from the same history (TDCIM and iPID, 000-eq.
    # 32 with Table 1): a switch within it needs no slew limit. '' : a family of its own.
    family: ClassVar[str] = ''
    # After a switch to another law the effort step per tick is limited, starting at the
    # step the predecessor was making and doubling each tick, for at most this many ticks
    # (or until the limit exceeds the effort range). Bumpless: the first commands start
    # from the applied effort and move no faster than the loop was moving; the new law's
    # incremental form reads the limited effort as applied, so nothing winds up.
    SLEW_TICKS: ClassVar[int] = 64

    _theta1 = JointVector()
    _theta2 = JointVector()
    _ref1 = JointVector()
    _ref2 = JointVector()
    _effort_prev = JointVector()
    _effort_before = JointVector()     # τ(k−2): the law's output before _effort_prev
    _error_star_sum = JointVector()
    # their storage, as the hot path reads and writes it
    _theta1_v: Values
    _theta2_v: Values
    _ref1_v: Values
    _ref2_v: Values
    _effort_prev_v: Values
    _effort_before_v: Values
    _error_star_sum_v: Values

    def __init__(self, n_joints: int, sample_period: float,
                 effort_limit: Any = float('inf'), tde_effort: str = 'measured',
                 loop_delay: float = 0.0) -> None:
        if isinstance(n_joints, bool) or not isinstance(n_joints, int) or n_joints < 1:
            raise ConfigError(f'n_joints: {n_joints!r} must be an integer >= 1')
        self.n_joints = n_joints
        self.sample_period = float(SAMPLE_PERIOD_SPEC.check(sample_period))
        self.effort_limit = spec_array(EFFORT_LIMIT_SPEC, effort_limit, n_joints)
        # which effort the time-delay estimate reads (laws without one: never used)
        self.tde = TdeEffort(tde_effort, loop_delay, self.sample_period)
        self._nan = np.full(n_joints, np.nan)
        self._scalar = n_joints <= SCALAR_MAX_JOINTS
        self._vectors = PathVectors(n_joints, self._scalar)
        self._kernel_constants: tuple[Values, ...] | None = None
        self.reset(np.zeros(n_joints), np.zeros(n_joints))

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_params(cls, params: Mapping[str, Any], n_joints: int) -> Law:
        """Build the law from flat parameters (params-file names), defaults filled in."""
        if TDE_EFFORT_SPEC in cls.SPECS:
            params = with_resolved_tde_effort(params)
        values = {spec.name: params.get(spec.name, spec.default) for spec in cls.SPECS}
        return cls(n_joints, **{key.replace('.', '_'): value for key, value in values.items()})

    @classmethod
    def specs(cls) -> tuple[ParamSpec, ...]:
        return cls.SPECS

    # ----------------------------------------------------------------- state
    def reset(self, position: Any, effort: Any, previous_position: Any = None,
              reference: Any = None) -> None:
        """Start from the present state: θ(k−1) = position, the arm at rest unless
        ``previous_position`` (θ(k−2)) is given, θ_d(k−1) = ``reference`` (default: the
        position), τ(k−1) = ``effort`` (the effort applied now, e.g. the holding torque)."""
        finite = self._vectors.finite
        theta = finite('position', position)
        theta_prev = theta if previous_position is None else finite(
            'previous_position', previous_position)
        ref = theta if reference is None else finite('reference', reference)
        self._theta1 = theta.copy()
        self._theta2 = theta_prev.copy()
        self._ref1 = ref.copy()
        self._ref2 = ref.copy()
        self._effort_prev = finite('effort', effort).copy()
        self._effort_before_v = self._effort_prev_v
        self._older_v = (self._effort_prev_v,) * (self.tde_history - 1)
        self._slew: SlewLimit | None = None
        self._error_star_sum = np.zeros(self.n_joints)
        self._reset_law_state(None)
        effort = self._effort_prev_v
        self._last = LastSample(self._ref1_v, self._theta1_v, self._theta2_v,
                                self._vectors.constant(self._nan), effort, effort)

    def history(self) -> LawHistory:
        """Export the state a successor needs (see :class:`LawHistory`)."""
        return LawHistory(self.name, self._theta1.copy(), self._theta2.copy(),
                          self._ref1.copy(), self._ref2.copy(), self._effort_prev.copy(),
                          self._error_star_sum.copy(), self._law_state(),
                          np.abs(self._effort_prev - self._effort_before), self.family,
                          np.array(self._older_v, dtype=float).reshape(-1, self.n_joints))

    def restore(self, history: LawHistory) -> None:
        """Continue from another law's (or an older configuration's) state."""
        finite = self._vectors.finite
        self._theta1 = finite('position_prev', history.position_prev).copy()
        self._theta2 = finite('position_prev2', history.position_prev2).copy()
        self._ref1 = finite('reference_prev', history.reference_prev).copy()
        self._ref2 = finite('reference_prev2', history.reference_prev2).copy()
        self._effort_prev = finite('effort_prev', history.effort_prev).copy()
        self._error_star_sum = (np.zeros(self.n_joints) if history.error_star_sum is None
                                else finite('error_star_sum', history.error_star_sum))
        self._effort_before_v = self._effort_prev_v
        self._older_v = older_commands(self._effort_prev, history.recent_commands,
                                       self.tde_history, self._vectors)
        self._slew = None
        other = history.family or history.law
        if history.effort_step is not None and other != (self.family or self.name):
            self.limit_slew(history.effort_step)
        self._reset_law_state(history)

    # u(k−1) … u(k−tde_history) are kept for the aligned estimate
    tde_history: ClassVar[int] = 4

    def _estimate_effort(self) -> Values:
        """τ̃(k−1) from the law's own commands: u(k−1), or the aligned sum Σ w_i·u(k−i)
        (:meth:`TdeEffort.estimate <tdc_control.laws.tde_effort.TdeEffort.estimate>`)."""
        if self.tde.last_command_only:
            return self._effort_prev_v
        return self.tde.estimate((self._effort_prev_v,) + self._older_v, self._scalar)

    def limit_slew(self, effort_step: Any) -> None:
        """Start the slew limit from τ(k−1): the next command moves from it by at most
        ``effort_step`` per joint, the limit doubling per tick (``SLEW_TICKS``). How a law of
        another family takes over (:meth:`restore`), and how a controller re-activated after
        a pause resumes from the applied effort (``ControlLoop.activate``)."""
        if self.SLEW_TICKS <= 0:
            return
        step = self._vectors.finite('effort_step', effort_step)
        self._slew = SlewLimit.start(step, self._effort_prev, self.SLEW_TICKS)

    def _reset_law_state(self, history: LawHistory | None) -> None:
        """Initialise law-specific state; from ``history.extra`` if it came from this law."""

    def _law_state(self) -> dict[str, Array]:
        return {}

    # ----------------------------------------------------------------- one sample
    def step(self, reference: Any, position: Any, velocity_ref: Any = None,
             acceleration_ref: Any = None, applied_effort: Any = None) -> Array:
        """One control sample: θ_d(k), θ(k) → τ(k) (clamped to ``effort_limit``).

        ``applied_effort`` is τ(k−1) as the drive applied it; when omitted the law's own
        clamped output of the previous sample is used. ``velocity_ref`` and
        ``acceleration_ref`` (θ̇_d, θ̈_d) are used by laws that take them.
        """
        vectors = self._vectors
        theta_d = vectors.input('reference', reference)
        theta = vectors.input('position', position)
        effort_prev = (self._estimate_effort() if applied_effort is None
                       or not self.tde.reads_measured
                       else vectors.input('applied_effort', applied_effort))
        constants = self._kernel_constants or self._prepare()
        raw, tde, law_state = self._equation(theta_d, theta, effort_prev, velocity_ref,
                                             acceleration_ref, constants)
        # Any NaN or ±inf among the inputs propagates into τ, so one check of the output
        # covers them all (the inputs are searched only when it fails). Nothing is
        # committed before it: a rejected sample leaves the law as it was.
        if not math.isfinite(sum(raw) if self._scalar else np.add.reduce(raw)):
            reject_non_finite(raw, reference=reference, position=position,
                              velocity_ref=velocity_ref, acceleration_ref=acceleration_ref,
                              applied_effort=(applied_effort if self.tde.reads_measured
                                              else None))
        effort = self._saturation.clamp(raw)
        if self._slew is not None:
            effort, self._slew = self._slew.apply(effort, self._effort_prev,
                                                  self.effort_limit, self._scalar)
        self._commit(law_state, effort_prev)
        last = self._last
        last.reference, last.position, last.position_prev = theta_d, theta, self._theta1_v
        last.time_delay_estimate, last.effort_unsaturated, last.effort = tde, raw, effort
        self._ref2_v = self._ref1_v
        self._ref1_v = theta_d
        self._theta2_v = self._theta1_v
        self._theta1_v = theta
        self._effort_before_v = self._effort_prev_v
        older = self._older_v
        self._older_v = (self._effort_prev_v, *older[:-1])
        self._effort_prev_v = effort
        return np.array(effort) if self._scalar else effort

    def _run(self, kernel: Callable[..., tuple[Values, ...]], *values: Values
             ) -> tuple[Values, ...]:
        """``kernel`` over the joints: mapped on floats (scalar path) or once on arrays;
        one tuple (or array) per output of the kernel."""
        if self._scalar:
            return tuple(zip(*map(kernel, *values)))
        return kernel(*values)

    def _prepare(self) -> tuple[Values, ...]:
        """The kernel's constant per-joint arguments in the path's representation (built at
        the first step: the laws set their constants after the base constructor)."""
        constant = self._vectors.constant
        self._saturation = Saturation(self.effort_limit, self._vectors)
        self._nan_v = constant(np.nan)          # Ĥ of the laws that have none
        self._kernel_constants = tuple(constant(c) for c in self._constants())
        return self._kernel_constants

    @abc.abstractmethod
    def _constants(self) -> tuple[Any, ...]:
        """The constant arguments the law's kernel takes after the state (per joint)."""

    @abc.abstractmethod
    def _equation(self, theta_d: Values, theta: Values, effort_prev: Values,
                  velocity_ref: Any, acceleration_ref: Any, constants: tuple[Values, ...]
                  ) -> tuple[Values, Values, Any]:
        """(τ(k) unsaturated, Ĥ(k), law state to commit) by the law's kernel (:meth:`_run`);
        the state attributes still hold k−1 and k−2. Ĥ is NaN where the law has none."""

    def _commit(self, law_state: Any, effort_prev: Values) -> None:
        """Commit law-specific state after an accepted sample (``effort_prev``: τ(k−1) as
        used by the sample)."""

    @property
    def _inv_l(self) -> float:
        return 1.0 / self.sample_period

    @property
    def _inv_l2(self) -> float:
        return 1.0 / (self.sample_period * self.sample_period)

    # ----------------------------------------------------------------- introspection
    @property
    def effort_unsaturated(self) -> Array:
        """τ(k) before saturation, of the last sample."""
        return np.array(self._last.effort_unsaturated, dtype=float)

    @property
    def time_delay_estimate(self) -> Array:
        """Ĥ(k) = τ(k−1) − M̄·θ̈(k−1) of the last sample (NaN for laws without one)."""
        return np.array(self._last.time_delay_estimate, dtype=float)

    @property
    def internals(self) -> LawInternals:
        """The last sample's reference, position, e, e*, Ĥ, unsaturated and applied effort."""
        return self._last.internals()
