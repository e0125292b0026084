"""What the loop takes in: an accepted sample, a rejected one, the joint map by name and the
sample envelope (position, velocity and effort limits).
"""

from __future__ import annotations

import operator
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from tdc_control.laws.base import SCALAR_MAX_JOINTS
from tdc_control.loop.node_specs import MAX_SAMPLE_MAGNITUDE
from tdc_control.params import (
    ConfigError,
    Params,
    joint_array,
)

INF = float('inf')


class Sample(NamedTuple):
    """One accepted joint_states message, in the controller's ``joints`` order: position
    (rad), velocity (rad/s) and the applied effort where the message has them. (A
    NamedTuple: built once per tick, a quarter of a frozen dataclass's cost.)"""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray | None
    effort: np.ndarray | None


@dataclass(frozen=True)
class Rejected:
    """A joint_states message that gives no sample, and why (``missing_joint``,
    ``duplicate_names``, ``length_mismatch``, ``non_finite``)."""

    stamp_ns: int
    reason: str


def joint_ranges(name: str, pairs: Any, n_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) per joint from a parameter of ``[low, high]`` for every joint or ``low1,
    high1, low2, high2, …`` per joint; ConfigError names ``name``, the value and the rule."""
    try:
        flat = np.array(pairs, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f'{name}: {pairs!r} is not a list of numbers') from None
    if flat.size == 2:
        flat = np.tile(flat, n_joints)
    if flat.size != 2 * n_joints:
        raise ConfigError(f'{name}: {pairs!r} has {flat.size} values; expected 2 (low, high '
                          f'for every joint) or {2 * n_joints} (low, high per joint)')
    low, high = flat[0::2], flat[1::2]
    if np.isnan(flat).any() or not (low < high).all():
        raise ConfigError(f'{name}: {pairs!r} must be pairs of numbers with low < high')
    return low, high


@dataclass(frozen=True)
class Envelope:
    """The range of a plausible sample per joint: position (rad) in [low, high], |velocity|
    (rad/s) and |effort| at most their limits, every value within
    :data:`MAX_SAMPLE_MAGNITUDE`. A sample outside is rejected, never fed to the law."""

    position_low: np.ndarray
    position_high: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray

    @classmethod
    def from_params(cls, params: Params, n_joints: int) -> Envelope:
        """From the ``envelope.*`` parameters; ConfigError names the field, value and rule."""
        name = 'envelope.position_limits'
        low, high = joint_ranges(name, params.get(name, [-INF, INF]), n_joints)
        velocity = joint_array('envelope.velocity_limit',
                               params.get('envelope.velocity_limit', INF), n_joints,
                               positive=True, allow_inf=True)
        effort = joint_array('envelope.effort_limit', params.get('envelope.effort_limit', INF),
                             n_joints, positive=True, allow_inf=True)
        cap = MAX_SAMPLE_MAGNITUDE
        return cls(np.maximum(low, -cap), np.minimum(high, cap), np.minimum(velocity, cap),
                   np.minimum(effort, cap))

    # Few joints: (low, high) of θ, θ̇, τ concatenated, as Python floats (numpy's per-call
    # cost on tiny arrays was 5 µs of the path from sample to command); None above.
    _scalar_bounds: tuple[tuple[float, ...], tuple[float, ...]] | None = field(
        init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if self.position_low.size <= SCALAR_MAX_JOINTS:
            low = np.concatenate((self.position_low, -self.velocity_limit, -self.effort_limit))
            high = np.concatenate((self.position_high, self.velocity_limit, self.effort_limit))
            object.__setattr__(self, '_scalar_bounds',
                               (tuple(low.tolist()), tuple(high.tolist())))

    def violation(self, sample: Sample) -> str:
        """'' if ``sample`` is inside, else the reason: ``non_finite`` or
        ``out_of_envelope``. (NaN fails every comparison: the fast test catches it too.)"""
        bounds = self._scalar_bounds
        if bounds is not None and sample.velocity is not None and sample.effort is not None:
            # −limit ≤ x ≤ limit ⇔ |x| ≤ limit: the array test's comparisons, on floats
            values = (sample.position.tolist() + sample.velocity.tolist()
                      + sample.effort.tolist())
            if all(map(operator.le, bounds[0], values)) and all(
                    map(operator.le, values, bounds[1])):
                return ''
            return self._outside_reason(sample)
        position, velocity, effort = sample.position, sample.velocity, sample.effort
        if (((position >= self.position_low) & (position <= self.position_high)).all()
                and (velocity is None or (np.abs(velocity) <= self.velocity_limit).all())
                and (effort is None or (np.abs(effort) <= self.effort_limit).all())):
            return ''
        return self._outside_reason(sample)

    @staticmethod
    def _outside_reason(sample: Sample) -> str:
        values = [v for v in (sample.position, sample.velocity, sample.effort) if v is not None]
        if not all(np.isfinite(v).all() for v in values):
            return 'non_finite'
        return 'out_of_envelope'


class JointMap:
    """Indices of the controlled joints in a message's name list (cached per name list)."""

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = tuple(joints)
        self._names: tuple[str, ...] | None = None
        self._index: np.ndarray | None = None
        self._error = ''

    def lookup(self, names: Sequence[str]) -> tuple[np.ndarray | None, str]:
        """(indices, '') or (None, reason) with reason duplicate_names / missing_joint."""
        key = tuple(names)
        if key != self._names:
            self._names = key
            self._index, self._error = None, ''
            if len(set(key)) != len(key):
                self._error = 'duplicate_names'
            else:
                position = {name: i for i, name in enumerate(key)}
                missing = [j for j in self.joints if j not in position]
                if missing:
                    self._error = 'missing_joint'
                else:
                    self._index = np.array([position[j] for j in self.joints], dtype=np.intp)
        return self._index, self._error
