"""References that arrive as messages, sampled at the control tick (no ROS import).

TDCIM differences θ_d(k) − θ_d(k−1) and divides by L² (000-eq. 18), so θ_d must be a smooth
function of the tick's time, never "the latest message": a reference that changes out of
step with the ticks puts its steps straight into the torque. The stream here therefore
keeps the knots it was given and interpolates at the tick's stamp.

Segment interpolation follows ros2_control's joint_trajectory_controller
(``Trajectory::interpolate_between_points``): with position, velocity and acceleration on
both knots a quintic, with position and velocity a cubic (Hermite), with positions only a
line. Times are in seconds on the clock of the joint_states stamps.

- :class:`ReferenceStream`: knots from a stream (``~/reference``, sensor_msgs/JointState);
  before the first knot its value, between knots the segment, after the last knot its
  position held for at most ``timeout`` s, then *stale* (still held: the only value that
  does not jump, but reported).

The ``~/joint_trajectory`` reference (one JointTrajectory, JTC's timing and validation) is
:mod:`tdc_control.reference.trajectory`; it shares :func:`polynomial_segment`.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.reference.generators import ReferenceSample

Array = np.ndarray


@dataclass(frozen=True)
class Knot:
    """A point in time (s) with position (rad), and velocity, acceleration where given."""

    time: float
    position: Array
    velocity: Array | None = None
    acceleration: Array | None = None


def make_knot(time_s: float, n_joints: int, position: Any, velocity: Any = None,
              acceleration: Any = None, field: str = 'reference') -> Knot:
    """A validated :class:`Knot`; empty velocity/acceleration lists mean "not given".

    Raises ``ValueError`` naming the field when a length is not ``n_joints`` or a value is
    not finite.
    """
    if not math.isfinite(time_s):
        raise ValueError(f'{field}.time: {time_s!r} must be finite')

    def vector(name: str, value: Any, required: bool) -> Array | None:
        if value is None or (not required and len(value) == 0):
            return None
        array = np.asarray(value, dtype=float).reshape(-1)
        if array.shape != (n_joints,):
            raise ValueError(f'{field}.{name}: {len(array)} values; expected {n_joints}')
        if not np.isfinite(array).all():
            raise ValueError(f'{field}.{name}: {list(array)!r} must be finite')
        return array

    pos = vector('position', position, True)
    assert pos is not None
    return Knot(float(time_s), pos, vector('velocity', velocity, False),
                vector('acceleration', acceleration, False))


def interpolate(a: Knot, b: Knot, time_s: float) -> ReferenceSample:
    """Sample the segment a → b at ``time_s`` like joint_trajectory_controller does.

    Quintic when both knots have velocity and acceleration, cubic with velocity, linear
    with positions only (its velocity is the chord's slope, no acceleration).
    """
    velocities = a.velocity is not None and b.velocity is not None
    accelerations = velocities and a.acceleration is not None and b.acceleration is not None
    return polynomial_segment(a.position, a.velocity if velocities else None,
                              a.acceleration if accelerations else None, b.position,
                              b.velocity if velocities else None,
                              b.acceleration if accelerations else None,
                              time_s - a.time, b.time - a.time)


def polynomial_segment(p0: Array, v0: Array | None, a0: Array | None, p1: Array,
                       v1: Array | None, a1: Array | None, elapsed_s: float,
                       duration_s: float) -> ReferenceSample:
    """The segment of ``Trajectory::interpolate_between_points`` (joint_trajectory_controller)
    from (p0, v0, a0) to (p1, v1, a1) over ``duration_s``, at ``elapsed_s`` into it: quintic
    with velocities and accelerations (both ends), cubic with velocities, else linear (its
    velocity the chord's slope, acceleration None). A zero duration keeps p0 (and v0)."""
    t = elapsed_s
    if v0 is None or v1 is None:
        slope = (p1 - p0) / duration_s if duration_s != 0.0 else np.zeros_like(p0)
        return ReferenceSample(p0 + slope * t, slope, None)
    if a0 is None or a1 is None:
        c2 = c3 = np.zeros_like(p0)
        if duration_s != 0.0:
            d1, d2, d3 = duration_s, duration_s**2, duration_s**3
            c2 = (-3.0 * p0 + 3.0 * p1 - 2.0 * v0 * d1 - v1 * d1) / d2
            c3 = (2.0 * p0 - 2.0 * p1 + v0 * d1 + v1 * d1) / d3
        return ReferenceSample(p0 + t * (v0 + t * (c2 + t * c3)),
                               v0 + t * (2.0 * c2 + 3.0 * t * c3), 2.0 * c2 + 6.0 * t * c3)
    c3 = c4 = c5 = np.zeros_like(p0)
    if duration_s != 0.0:
        d1, d2, d3, d4, d5 = (duration_s**i for i in range(1, 6))
        c3 = (-20.0 * p0 + 20.0 * p1 - 3.0 * a0 * d2 + a1 * d2 - 12.0 * v0 * d1
              - 8.0 * v1 * d1) / (2.0 * d3)
        c4 = (30.0 * p0 - 30.0 * p1 + 3.0 * a0 * d2 - 2.0 * a1 * d2 + 16.0 * v0 * d1
              + 14.0 * v1 * d1) / (2.0 * d4)
        c5 = (-12.0 * p0 + 12.0 * p1 - a0 * d2 + a1 * d2 - 6.0 * v0 * d1
              - 6.0 * v1 * d1) / (2.0 * d5)
    c2 = 0.5 * a0
    position = p0 + t * (v0 + t * (c2 + t * (c3 + t * (c4 + t * c5))))
    velocity = v0 + t * (2.0 * c2 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)))
    acceleration = 2.0 * c2 + t * (6.0 * c3 + t * (12.0 * c4 + t * 20.0 * c5))
    return ReferenceSample(position, velocity, acceleration)


def held(knot: Knot) -> ReferenceSample:
    """The knot's position held: zero velocity and acceleration."""
    zeros = np.zeros_like(knot.position)
    return ReferenceSample(knot.position, zeros, zeros.copy())


class ReferenceStream:
    """Knots appended as they arrive (any order); ``sample(t)`` interpolates at a tick.

    ``timeout`` (s) bounds the hold after the last knot: beyond it ``sample`` reports
    ``'stale'``. Knots older than the two bracketing the latest sampled time are dropped
    (``max_knots`` bounds the memory in any case).
    """

    def __init__(self, n_joints: int, timeout: float, max_knots: int = 100_000) -> None:
        if not timeout > 0.0:
            raise ValueError(f'reference.timeout: {timeout!r} must be > 0')
        self.n_joints = n_joints
        self.timeout = float(timeout)
        self.max_knots = max_knots
        self._times: list[float] = []
        self._knots: list[Knot] = []

    def __len__(self) -> int:
        return len(self._knots)

    def add(self, knot: Knot) -> None:
        """Insert ``knot`` in time order; a knot at an existing time replaces it."""
        if knot.position.shape != (self.n_joints,):
            raise ValueError(f'reference.position: {knot.position.size} values; expected '
                             f'{self.n_joints}')
        index = bisect.bisect_left(self._times, knot.time)
        if index < len(self._times) and self._times[index] == knot.time:
            self._knots[index] = knot
            return
        self._times.insert(index, knot.time)
        self._knots.insert(index, knot)
        if len(self._knots) > self.max_knots:
            del self._times[0], self._knots[0]

    def sample(self, time_s: float) -> tuple[ReferenceSample | None, str]:
        """(θ_d sample, status) at ``time_s``; status is ``'ok'``, ``'early'`` (before the
        first knot: its value), ``'hold'`` (after the last, within ``timeout``),
        ``'stale'`` (held longer than ``timeout``) or ``'empty'`` (no knot: None)."""
        times = self._times
        if not times:
            return None, 'empty'
        index = bisect.bisect_right(times, time_s)
        if index == 0:
            return held(self._knots[0]), 'early'
        if index == len(times):
            last = self._knots[-1]
            status = 'hold' if time_s - last.time <= self.timeout else 'stale'
            if time_s == last.time:
                status = 'ok'
            self._prune(index - 1)
            return ReferenceSample(last.position, last.velocity if status == 'ok' else
                                   np.zeros_like(last.position),
                                   last.acceleration if status == 'ok' else
                                   np.zeros_like(last.position)), status
        a, b = self._knots[index - 1], self._knots[index]
        self._prune(index - 1)
        return interpolate(a, b, time_s), 'ok'

    def _prune(self, keep_from: int) -> None:
        # Keep one knot before the bracket: ticks never go back except on a reset.
        drop = keep_from - 1
        if drop > 0:
            del self._times[:drop], self._knots[:drop]

    def clear(self) -> None:
        self._times.clear()
        self._knots.clear()
