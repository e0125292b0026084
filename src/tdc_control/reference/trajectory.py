"""The ``~/joint_trajectory`` reference as ros2_controllers' joint_trajectory_controller (JTC,
branch jazzy) runs it for an effort interface; pure (no ROS import).

What JTC does, and so does :class:`JointTrajectoryReference`:

- **Validation on reception** (``validate_trajectory_msg``), in this order: without
  ``allow_partial_joints_goal`` the trajectory names as many joints as the controller; at
  least one joint name and one point; every name a controller joint; without
  ``allow_nonzero_velocity_at_trajectory_end`` every velocity of the last point within
  float epsilon of 0; with a non-zero ``header.stamp``, an end (stamp + last
  ``time_from_start``) not before *now*; ``time_from_start`` strictly increasing; positions
  of every joint on every point, velocities and accelerations either empty or one per joint.
  A rejected trajectory changes nothing: the previous one goes on.
- **Start** at the next tick (``update()``): joints missing from a partial trajectory are held
  at the measured position (velocity and acceleration 0, ``fill_partial_goal``), the points
  reordered to the controller's joints (``sort_to_local_joint_order``). A zero stamp starts
  the trajectory at that tick. The state it starts from (``set_point_before_trajectory_msg``)
  is the measured state at that tick (default) or, with ``interpolate_from_desired_state``,
  the last command: JTC commands the trajectory sampled one update period ahead and keeps it
  with the time of the tick that commanded it, so the new trajectory starts from the old
  one's value at this tick, placed one period earlier. The start state has zero velocity and
  acceleration where it has none and the first point has them.
- **Sampling** (``Trajectory::sample``) at the tick's stamp: before the first point's time
  (stamp + its ``time_from_start``) the segment from the start state to the first point
  (so a future stamp moves at once, to arrive at the first point on time); then point to
  point, a segment ``[t_i, t_i+1)``; after the last point, the last point (its velocity and
  acceleration as given, zeros where not). A segment is quintic when both ends have
  velocities and accelerations, cubic with velocities, linear otherwise
  (``interpolate_between_points``). A trajectory whose first points are already past when it
  starts is joined where it is at that tick: θ_d steps there (JTC does the same; reported,
  :class:`Started`).

Stricter than JTC, on purpose (each a rejection reason of its own):

- ``non_finite``: a NaN or infinite position, velocity or acceleration (JTC has no check; it
  would command NaN);
- ``duplicate_joint_names`` (JTC's reordering then writes one joint twice and leaves
  another with a stale value);
- ``accelerations_without_velocities`` on a point (no interpolation branch of JTC matches a
  segment with accelerations but no velocities: it outputs position 0);
- ``position_limit``: a point's position outside the joint's range (the controller's
  ``trajectory_position_limits``, by default the URDF's ``<limit lower upper>``), the
  check MoveIt and ros2_control's joint limiters make before a path reaches the arm.

Efforts on points are accepted and ignored (JTC with an effort interface adds them as a
feed-forward; here the law computes the effort). Times are integer nanoseconds, as
rclcpp::Time; JTC's update counts time by adding the period to the first tick's time, which
is the tick's stamp when ticks are evenly spaced (lockstep).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.reference.generators import ReferenceSample
from tdc_control.reference.stream import polynomial_segment

NS_PER_S = 1_000_000_000
# std::numeric_limits<float>::epsilon(): JTC's "zero" for the last point's velocity
FLOAT_EPSILON = float(np.finfo(np.float32).eps)

REASONS = ('joint_count', 'no_joint_names', 'no_points', 'unknown_joint',
           'nonzero_end_velocity', 'ended_in_past', 'time_not_increasing', 'length_mismatch',
           'duplicate_joint_names', 'accelerations_without_velocities', 'non_finite',
           'position_limit')
"""Every rejection reason, JTC's first (in its order of checking), then the stricter ones."""

Array = np.ndarray


@dataclass(frozen=True)
class TrajectoryPoint:
    """One ``trajectory_msgs/JointTrajectoryPoint`` as plain data (an empty tuple: not given)."""

    time_from_start_ns: int
    positions: tuple[float, ...] = ()
    velocities: tuple[float, ...] = ()
    accelerations: tuple[float, ...] = ()
    effort: tuple[float, ...] = ()


@dataclass(frozen=True)
class Trajectory:
    """One ``trajectory_msgs/JointTrajectory``; ``stamp_ns`` 0: start at the tick taking it."""

    joint_names: tuple[str, ...]
    points: tuple[TrajectoryPoint, ...]
    stamp_ns: int = 0


@dataclass(frozen=True)
class TrajectoryOptions:
    """JTC's parameters of the same names (defaults as JTC Jazzy), and the position range
    (rad) of each controller joint that every point must keep (empty: none)."""

    allow_partial_joints_goal: bool = False
    allow_nonzero_velocity_at_trajectory_end: bool = False
    interpolate_from_desired_state: bool = False
    position_low: tuple[float, ...] = ()
    position_high: tuple[float, ...] = ()

    @classmethod
    def from_params(cls, params: Any) -> TrajectoryOptions:
        partial, nonzero_end, from_desired = (bool(params[name]) for name in OPTION_NAMES)
        return cls(partial, nonzero_end, from_desired)


OPTION_NAMES = ('allow_partial_joints_goal', 'allow_nonzero_velocity_at_trajectory_end',
                'interpolate_from_desired_state')


@dataclass(frozen=True)
class Rejection:
    """Why a trajectory was refused: ``reason`` one of :data:`REASONS`, ``message`` for the log
    (the field, the value and the rule)."""

    reason: str
    message: str


def check_trajectory(trajectory: Trajectory, joints: Sequence[str], options: TrajectoryOptions,
                     now_ns: int | None) -> Rejection | None:
    """JTC's ``validate_trajectory_msg`` and the stricter checks (module docstring); None if
    accepted. ``now_ns`` None (no clock yet): the end-in-the-past check is left out."""
    names, points = trajectory.joint_names, trajectory.points
    if not options.allow_partial_joints_goal and len(names) != len(joints):
        return Rejection('joint_count', f'joint_trajectory.joint_names: {list(names)!r} name '
                         f'{len(names)} joints; expected the {len(joints)} controller joints '
                         f'{list(joints)!r} (allow_partial_joints_goal is false)')
    if not names:
        return Rejection('no_joint_names', 'joint_trajectory.joint_names: empty')
    if not points:
        return Rejection('no_points', 'joint_trajectory.points: empty; expected at least one')
    unknown = [name for name in names if name not in joints]
    if unknown:
        return Rejection('unknown_joint', f'joint_trajectory.joint_names: {unknown!r} not '
                         f'controller joints {list(joints)!r}')
    if not options.allow_nonzero_velocity_at_trajectory_end:
        moving = [(names[i] if i < len(names) else i, v)
                  for i, v in enumerate(points[-1].velocities) if abs(v) > FLOAT_EPSILON]
        if moving:
            return Rejection('nonzero_end_velocity', f'joint_trajectory.points[-1].velocities: '
                             f'{moving!r} not 0 (allow_nonzero_velocity_at_trajectory_end is '
                             'false)')
    if trajectory.stamp_ns != 0 and now_ns is not None:
        end_ns = trajectory.stamp_ns + points[-1].time_from_start_ns
        if end_ns < now_ns:
            return Rejection('ended_in_past', f'joint_trajectory: ends at {end_ns * 1e-9:.9f} s '
                             f'(header.stamp + last time_from_start), before now '
                             f'{now_ns * 1e-9:.9f} s')
    count = len(names)
    for i, point in enumerate(points):
        if i > 0 and point.time_from_start_ns <= points[i - 1].time_from_start_ns:
            return Rejection('time_not_increasing', f'joint_trajectory.points[{i}]'
                             f'.time_from_start: {point.time_from_start_ns * 1e-9:.9f} s after '
                             f'{points[i - 1].time_from_start_ns * 1e-9:.9f} s; expected '
                             'strictly increasing')
        for name, values, may_be_empty in (('positions', point.positions, False),
                                           ('velocities', point.velocities, True),
                                           ('accelerations', point.accelerations, True)):
            if len(values) != count and not (may_be_empty and not values):
                return Rejection('length_mismatch', f'joint_trajectory.points[{i}].{name}: '
                                 f'{len(values)} values; expected {count} (one per joint name'
                                 f'{", or none" if may_be_empty else ""})')
    if len(set(names)) != len(names):
        return Rejection('duplicate_joint_names', f'joint_trajectory.joint_names: {list(names)!r} '
                         'names a joint twice')
    for i, point in enumerate(points):
        if point.accelerations and not point.velocities:
            return Rejection('accelerations_without_velocities', f'joint_trajectory.points[{i}]'
                             ': accelerations without velocities; expected velocities too')
        for name in ('positions', 'velocities', 'accelerations'):
            values = getattr(point, name)
            if not all(math.isfinite(v) for v in values):
                return Rejection('non_finite', f'joint_trajectory.points[{i}].{name}: '
                                 f'{list(values)!r} must be finite')
    return _outside_limits(trajectory, joints, options)


def _outside_limits(trajectory: Trajectory, joints: Sequence[str], options: TrajectoryOptions
                    ) -> Rejection | None:
    """The first point position outside its joint's range (``position_limit``), or None."""
    if not options.position_low:
        return None
    index = [joints.index(name) for name in trajectory.joint_names]
    for i, point in enumerate(trajectory.points):
        for name, j, value in zip(trajectory.joint_names, index, point.positions):
            low, high = options.position_low[j], options.position_high[j]
            if not low <= value <= high:
                return Rejection('position_limit', f'joint_trajectory.points[{i}].positions: '
                                 f'{name} {value:g} rad is outside its range [{low:g}, '
                                 f'{high:g}] rad (trajectory_position_limits)')
    return None


@dataclass(frozen=True)
class Started:
    """A received trajectory started; ``late_ns`` > 0: its first point's time was that long
    past (θ_d joins it where it is, as JTC)."""

    late_ns: int


@dataclass(frozen=True)
class State:
    """A state a trajectory starts from: position (rad), velocity and acceleration if known."""

    position: Array
    velocity: Array | None = None
    acceleration: Array | None = None


@dataclass
class _Active:
    """A started trajectory in the controller's joint order: absolute point times (ns)."""

    start_time_ns: int            # time_before_traj_msg_: when it started (the start state's)
    start: State                  # state_before_traj_msg_
    times_ns: list[int]           # stamp (or start tick) + time_from_start, per point
    points: list[State]


def _ordered(values: Sequence[float], order: Sequence[int], fill: Array) -> Array | None:
    """``values`` (trajectory's joint order) in the controller's order, ``fill`` for joints the
    trajectory does not name (order index −1); None if not given."""
    if not values:
        return None
    return np.array([values[k] if k >= 0 else fill[j] for j, k in enumerate(order)])


def _positions(values: Sequence[float], order: Sequence[int], fill: Array) -> Array:
    positions = _ordered(values, order, fill)
    assert positions is not None       # checked: every point has positions
    return positions


class JointTrajectoryReference:
    """θ_d from ``~/joint_trajectory`` as JTC (module docstring): ``receive`` a trajectory (its
    validation), ``update`` at each tick before sampling it (a received trajectory starts),
    ``sample`` θ_d at a stamp; ``hold`` a position (start-up, reset: JTC's activation)."""

    def __init__(self, joints: Sequence[str], options: TrajectoryOptions,
                 update_period_ns: int) -> None:
        if len(set(joints)) != len(joints) or not joints:
            raise ValueError(f'joints: {list(joints)!r} must be distinct joint names')
        if update_period_ns <= 0:
            raise ValueError(f'update_period_ns: {update_period_ns!r} must be > 0')
        self.joints = tuple(joints)
        self.options = options
        self.update_period_ns = int(update_period_ns)
        self._received: tuple[Trajectory, bool] | None = None   # (trajectory, checked)
        self._active: _Active | None = None
        self._last_update_ns: int | None = None

    def hold(self, position: Array, now_ns: int) -> None:
        """Hold ``position`` (JTC on activation: a one-point trajectory, no last command)."""
        start = State(np.array(position, dtype=float))
        self._active = _Active(now_ns, start, [now_ns], [start])
        self._last_update_ns = None

    def receive(self, trajectory: Trajectory, now_ns: int | None) -> Rejection | None:
        """A trajectory from the topic, checked at ``now_ns`` (the clock when it arrives; None
        before the first tick: checked again when it starts). It starts at the next update."""
        rejection = check_trajectory(trajectory, self.joints, self.options, now_ns)
        if rejection is None:
            self._received = (trajectory, now_ns is not None)
        return rejection

    def update(self, now_ns: int, position: Array, velocity: Array | None
               ) -> Rejection | Started | None:
        """The start of a tick at ``now_ns`` with the measured state: a received trajectory
        starts here (:class:`Started`), or is rejected if it was received before any clock
        and has ended since. Call once per tick, before :meth:`sample`."""
        result: Rejection | Started | None = None
        if self._received is not None:
            trajectory, checked = self._received
            self._received = None
            if not checked:
                result = check_trajectory(trajectory, self.joints, self.options, now_ns)
            if result is None:
                result = self._start(trajectory, now_ns, np.asarray(position, dtype=float),
                                     velocity)
        self._last_update_ns = now_ns
        return result

    def accept(self, trajectory: Trajectory, now_ns: int, position: Array,
               velocity: Array | None) -> Rejection | Started | None:
        """Receive and start at once (a trajectory arriving at the tick it starts)."""
        return self.receive(trajectory, now_ns) or self.update(now_ns, position, velocity)

    def _start(self, trajectory: Trajectory, now_ns: int, position: Array,
               velocity: Array | None) -> Started:
        index = {name: k for k, name in enumerate(trajectory.joint_names)}
        order = [index.get(joint, -1) for joint in self.joints]
        zeros = np.zeros(len(self.joints))
        points = [State(_positions(p.positions, order, position),
                        _ordered(p.velocities, order, zeros),
                        _ordered(p.accelerations, order, zeros))
                  for p in trajectory.points]
        start_ns = trajectory.stamp_ns or now_ns
        times = [start_ns + p.time_from_start_ns for p in trajectory.points]
        if (self.options.interpolate_from_desired_state and self._last_update_ns is not None
                and self._active is not None):
            # JTC's last command: the previous trajectory one update period ahead of the last
            # tick, kept with that tick's time
            before_ns = self._last_update_ns
            commanded = self.sample(before_ns + self.update_period_ns)[0]
            assert commanded is not None
            start = State(commanded.position, commanded.velocity, commanded.acceleration)
        else:
            before_ns = now_ns
            start = State(position, None if velocity is None else np.asarray(velocity, float))
        first = points[0]
        n = len(self.joints)
        if start.velocity is None and first.velocity is not None:
            start = State(start.position, np.zeros(n), start.acceleration)
        if start.acceleration is None and first.acceleration is not None:
            start = State(start.position, start.velocity, np.zeros(n))
        self._active = _Active(before_ns, start, times, points)
        return Started(max(0, now_ns - times[0]))

    def sample(self, time_ns: int) -> tuple[ReferenceSample | None, str]:
        """(θ_d, status) at ``time_ns``: ``'before'`` (ahead of the start state's time: that
        state held; JTC has no sample there), ``'ok'``, ``'done'`` (after the last point) or
        ``'none'`` (nothing held or started yet: None)."""
        active = self._active
        if active is None:
            return None, 'none'
        if time_ns < active.start_time_ns:
            return _held(active.start.position), 'before'
        times = active.times_ns
        if time_ns < times[0]:
            return _segment(active.start_time_ns, active.start, times[0], active.points[0],
                            time_ns), 'ok'
        index = bisect.bisect_right(times, time_ns)
        if index < len(times):
            return _segment(times[index - 1], active.points[index - 1], times[index],
                            active.points[index], time_ns), 'ok'
        last = active.points[-1]
        zeros = np.zeros(len(self.joints))
        return ReferenceSample(last.position, zeros if last.velocity is None else last.velocity,
                               zeros if last.acceleration is None else last.acceleration), 'done'


def _held(position: Array) -> ReferenceSample:
    zeros = np.zeros_like(position)
    return ReferenceSample(position, zeros, zeros.copy())


def _segment(time_a_ns: int, a: State, time_b_ns: int, b: State, time_ns: int
             ) -> ReferenceSample:
    """JTC's ``interpolate_between_points`` at a time inside the segment: the degree from what
    both ends give."""
    elapsed_ns, length_ns = time_ns - time_a_ns, time_b_ns - time_a_ns
    velocities = a.velocity is not None and b.velocity is not None
    accelerations = velocities and a.acceleration is not None and b.acceleration is not None
    sample = polynomial_segment(
        a.position, a.velocity if velocities else None, a.acceleration if accelerations else None,
        b.position, b.velocity if velocities else None, b.acceleration if accelerations else None,
        elapsed_ns / NS_PER_S, length_ns / NS_PER_S)
    if sample.acceleration is None:
        return ReferenceSample(sample.position, sample.velocity, np.zeros_like(sample.position))
    return sample
