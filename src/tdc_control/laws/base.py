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
tick, so its first commands start from the applied effort instead of jumping (issue 16,
item 5: filtered_tdc → tdcim went 5.1 → −100 N·m in one tick).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from tdc_control.params import ConfigError, ParamSpec, spec_array

Array = np.ndarray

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

    def __init__(self, n_joints: int, sample_period: float,
                 effort_limit: Any = float('inf')) -> None:
        if isinstance(n_joints, bool) or not isinstance(n_joints, int) or n_joints < 1:
            raise ConfigError(f'n_joints: {n_joints!r} must be an integer >= 1')
        self.n_joints = n_joints
        self.sample_period = float(SAMPLE_PERIOD_SPEC.check(sample_period))
        self.effort_limit = spec_array(EFFORT_LIMIT_SPEC, effort_limit, n_joints)
        self._limited = bool(np.isfinite(self.effort_limit).any())
        self._nan = np.full(n_joints, np.nan)
        self.reset(np.zeros(n_joints), np.zeros(n_joints))

    # ----------------------------------------------------------------- construction
    @staticmethod
    def _check_coefficients(fields: str, **coefficients: Array) -> None:
        """Constants derived from the gains must be finite: a combination each rule accepts
        can still overflow double precision (``ipid.k = 1e300`` with ``ipid.t_i = 1e-12``
        gives L²·K/T_I = inf); refused naming the fields instead of a non-finite τ later."""
        for name, value in coefficients.items():
            if not np.all(np.isfinite(value)):
                raise ConfigError(f'{fields}: gives {name} = {np.asarray(value).tolist()!r}; '
                                  'expected finite (values too small or large for double '
                                  'precision)')

    @classmethod
    def from_params(cls, params: Mapping[str, Any], n_joints: int) -> Law:
        """Build the law from flat parameters (params-file names), defaults filled in."""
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
        theta = self._vector('position', position)
        theta_prev = theta if previous_position is None else self._vector(
            'previous_position', previous_position)
        ref = theta if reference is None else self._vector('reference', reference)
        self._theta1 = theta.copy()
        self._theta2 = theta_prev.copy()
        self._ref1 = ref.copy()
        self._ref2 = ref.copy()
        self._effort_prev = self._vector('effort', effort).copy()
        self._effort_before = self._effort_prev
        self._slew: Array | None = None
        self._slew_ticks = 0
        self._error_star_sum = np.zeros(self.n_joints)
        self._reset_law_state(None)
        self._tde = self._nan
        self._last = (ref, theta, theta_prev, self._nan, self._effort_prev, self._effort_prev)

    def history(self) -> LawHistory:
        """Export the state a successor needs (see :class:`LawHistory`)."""
        return LawHistory(self.name, self._theta1.copy(), self._theta2.copy(),
                          self._ref1.copy(), self._ref2.copy(), self._effort_prev.copy(),
                          self._error_star_sum.copy(), self._law_state(),
                          np.abs(self._effort_prev - self._effort_before), self.family)

    def restore(self, history: LawHistory) -> None:
        """Continue from another law's (or an older configuration's) state."""
        self._theta1 = self._vector('position_prev', history.position_prev).copy()
        self._theta2 = self._vector('position_prev2', history.position_prev2).copy()
        self._ref1 = self._vector('reference_prev', history.reference_prev).copy()
        self._ref2 = self._vector('reference_prev2', history.reference_prev2).copy()
        self._effort_prev = self._vector('effort_prev', history.effort_prev).copy()
        self._error_star_sum = (np.zeros(self.n_joints) if history.error_star_sum is None
                                else self._vector('error_star_sum', history.error_star_sum))
        self._effort_before = self._effort_prev
        self._slew, self._slew_ticks = None, 0
        other = history.family or history.law
        if (history.effort_step is not None and self.SLEW_TICKS > 0
                and other != (self.family or self.name)):
            step = self._vector('effort_step', history.effort_step)
            # never a zero limit: a loop at rest still gets moving (doubling from a floor)
            floor = 1e-6 * np.maximum(1.0, np.abs(self._effort_prev))
            self._slew, self._slew_ticks = np.maximum(step, floor), self.SLEW_TICKS
        self._reset_law_state(history)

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
        theta_d = self._as_vector('reference', reference)
        theta = self._as_vector('position', position)
        effort_prev = self._effort_prev
        if applied_effort is not None:
            self._effort_prev = self._as_vector('applied_effort', applied_effort)
        raw = self._compute(theta_d, theta, velocity_ref, acceleration_ref)
        # Any NaN or ±inf among the inputs propagates into τ, so one check of the output
        # covers them all (the inputs are searched only when it fails).
        if not math.isfinite(np.add.reduce(raw)):
            self._effort_prev = effort_prev
            self._reject_non_finite(raw, reference=reference, position=position,
                                    velocity_ref=velocity_ref,
                                    acceleration_ref=acceleration_ref,
                                    applied_effort=applied_effort)
        if self._limited:
            effort = np.minimum(np.maximum(raw, -self.effort_limit), self.effort_limit)
        else:
            effort = raw
        if self._slew is not None:
            effort = self._limit_slew(effort)
        self._after_step(theta_d, theta, raw, effort)
        self._last = (theta_d, theta, self._theta1, self._tde, raw, effort)
        self._ref2 = self._ref1
        self._ref1 = theta_d
        self._theta2 = self._theta1
        self._theta1 = theta
        self._effort_before = self._effort_prev
        self._effort_prev = effort
        return effort

    def _limit_slew(self, effort: Array) -> Array:
        """The first ticks after a switch: |τ(k) − τ(k−1)| ≤ limit, the limit doubling each
        tick from the predecessor's last step (see ``SLEW_TICKS``)."""
        limit = self._slew
        assert limit is not None
        base = self._effort_prev
        limited = np.minimum(np.maximum(effort, base - limit), base + limit)
        self._slew_ticks -= 1
        wider = 2.0 * limit
        done = self._slew_ticks <= 0 or bool(np.all(wider > 2.0 * self.effort_limit))
        self._slew = None if done else wider
        return limited

    @abc.abstractmethod
    def _compute(self, theta_d: Array, theta: Array, velocity_ref: Any,
                 acceleration_ref: Any) -> Array:
        """Return the unsaturated τ(k); history attributes still hold k−1 and k−2.

        Sets ``self._tde`` to the time-delay estimate Ĥ(k) (NaN where the law has none).
        Law state is committed in :meth:`_after_step`, not here: a sample rejected for a
        non-finite value must leave the law as it was.
        """

    def _after_step(self, theta_d: Array, theta: Array, raw: Array, effort: Array) -> None:
        """Commit law state after an accepted sample (saturation already applied)."""

    def _reject_non_finite(self, raw: Array, **inputs: Any) -> None:
        for name, value in inputs.items():
            if value is not None and not np.all(np.isfinite(np.asarray(value, dtype=float))):
                raise ValueError(f'{name}: {value!r} must be finite')
        raise ValueError(f'effort: the law computed a non-finite τ {raw!r} from finite inputs '
                         '(the loop has blown up)')

    # ----------------------------------------------------------------- shared estimates
    def _acceleration_prev(self, theta: Array) -> Array:
        """θ̈(k−1) = (θ(k) − 2θ(k−1) + θ(k−2)) / L², the central difference of 000-eq. (14)."""
        return (theta - 2.0 * self._theta1 + self._theta2) * self._inv_l2

    def _velocity(self, theta: Array) -> Array:
        """θ̇(k) = (θ(k) − θ(k−1)) / L, the backward difference of 000-eq. (15)."""
        return (theta - self._theta1) * self._inv_l

    def _error_star(self, theta_d: Array, theta: Array) -> Array:
        """e*(k) = θ_d(k) − θ*(k), θ*(k) = 2θ(k) − θ(k−1): 000-eqs. (26) and (28)."""
        return theta_d - 2.0 * theta + self._theta1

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
        return self._last[4]

    @property
    def time_delay_estimate(self) -> Array:
        """Ĥ(k) = τ(k−1) − M̄·θ̈(k−1) of the last sample (NaN for laws without one)."""
        return self._last[3]

    @property
    def internals(self) -> LawInternals:
        """The last sample's reference, position, e, e*, Ĥ, unsaturated and applied effort."""
        theta_d, theta, theta_prev, tde, raw, effort = self._last
        error_star = theta_d - 2.0 * theta + theta_prev
        return LawInternals(theta_d, theta, theta_d - theta, error_star, tde, raw, effort)

    def _vector(self, name: str, value: Any) -> Array:
        """``value`` as a finite float array of length n, or a ValueError naming ``name``."""
        array = self._as_vector(name, value)
        if not math.isfinite(np.add.reduce(array)):
            raise ValueError(f'{name}: {value!r} must be finite')
        return array

    def _as_vector(self, name: str, value: Any) -> Array:
        """``value`` as a float array of length n (a copy), or a ValueError naming ``name``."""
        if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (
                self.n_joints,):
            array = value.copy()
        else:
            try:
                array = np.asarray(value, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise ValueError(f'{name}: {value!r} is not a list of numbers') from None
            if array.size == 1 and self.n_joints > 1:
                array = np.full(self.n_joints, array[0])
            if array.shape != (self.n_joints,):
                raise ValueError(f'{name}: {value!r} has {array.size} values; expected '
                                 f'{self.n_joints}')
        return array
