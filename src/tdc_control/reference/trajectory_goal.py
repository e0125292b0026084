"""A ``control_msgs/action/FollowJointTrajectory`` goal as joint_trajectory_controller (JTC,
ros2_controllers branch jazzy) judges it; pure (no ROS import).

The trajectory of a goal is the ``~/joint_trajectory`` reference of
:mod:`tdc_control.trajectory` (its validation, start and sampling); this module adds what the
action has on top, from ``joint_trajectory_controller.cpp`` and ``tolerances.hpp``:

- **Validation** (``goal_received_callback``): the goal's trajectory is checked by
  :func:`~tdc_control.reference.trajectory.check_trajectory` (``validate_trajectory_msg``); JTC
  then rejects the goal. Each rejection reason has the result code the action definition gives it
  (:data:`REASON_CODES`: ``INVALID_JOINTS`` for the joint names, ``OLD_HEADER_TIMESTAMP`` for a
  trajectory that ended before now, ``INVALID_GOAL`` for the rest), carried to the client
  when the node accepts and aborts such a goal (``invalid_goal: abort``).
- **Tolerances** (``get_segment_tolerances``): the defaults from the parameters
  (``constraints.trajectory`` and ``constraints.goal`` per joint for the position,
  ``constraints.stopped_velocity_tolerance`` for the goal's velocity,
  ``constraints.goal_time``), each overridden by the goal's ``path_tolerance``,
  ``goal_tolerance`` and ``goal_time_tolerance`` (:func:`resolve_tolerance`: > 0 replaces the
  default, 0 keeps it, −1 erases it, any other negative value is illegal and the goal runs
  with the defaults, as in JTC, which logs it). A tolerance of 0 is not checked.
- **Monitoring** (``update()``), every tick with the error e = θ_d − θ (and θ̇_d − θ̇ when the
  state has velocities): before the last point's time (and always on the trajectory's first
  tick) every joint within its path tolerance, else ``PATH_TOLERANCE_VIOLATED``; from the last
  point's time on, every joint within its goal tolerance is ``SUCCESSFUL``, outside it the
  goal waits, for at most ``goal_time_tolerance`` past the end when that is not 0 (then
  ``GOAL_TOLERANCE_VIOLATED``; with 0 it waits until the joints get there).

What the node does with a verdict (hold the measured position after an abort or a cancel,
the last point after success) is in :mod:`tdc_control.ros.follow_joint_trajectory`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tdc_control.reference.trajectory import NS_PER_S, Rejection

# control_msgs/action/FollowJointTrajectory Result.error_code
SUCCESSFUL = 0
INVALID_GOAL = -1
INVALID_JOINTS = -2
OLD_HEADER_TIMESTAMP = -3
PATH_TOLERANCE_VIOLATED = -4
GOAL_TOLERANCE_VIOLATED = -5
CODE_NAMES = {SUCCESSFUL: 'SUCCESSFUL', INVALID_GOAL: 'INVALID_GOAL',
              INVALID_JOINTS: 'INVALID_JOINTS', OLD_HEADER_TIMESTAMP: 'OLD_HEADER_TIMESTAMP',
              PATH_TOLERANCE_VIOLATED: 'PATH_TOLERANCE_VIOLATED',
              GOAL_TOLERANCE_VIOLATED: 'GOAL_TOLERANCE_VIOLATED'}

REASON_CODES = {
    'joint_count': INVALID_JOINTS, 'no_joint_names': INVALID_JOINTS,
    'unknown_joint': INVALID_JOINTS, 'duplicate_joint_names': INVALID_JOINTS,
    'ended_in_past': OLD_HEADER_TIMESTAMP,
}
"""The result code of each :data:`tdc_control.reference.trajectory.REASONS` entry; any other:
``INVALID_GOAL``."""

# JointTolerance.msg: -1 erases a tolerance (JTC compares within float epsilon)
ERASE = -1.0
_ERASE_EPSILON = float(np.finfo(np.float32).eps)


def result_code(rejection: Rejection) -> int:
    """The FollowJointTrajectory result code of a refused trajectory."""
    return REASON_CODES.get(rejection.reason, INVALID_GOAL)


@dataclass(frozen=True)
class StateTolerance:
    """Bounds on |error| of one joint (0: not checked): position (rad), velocity (rad/s),
    acceleration (rad/s²)."""

    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 0.0

    def holds(self, position: float, velocity: float = 0.0, acceleration: float = 0.0) -> bool:
        """``check_state_tolerance_per_joint``: every bound that is > 0 holds."""
        return not ((self.position > 0.0 and abs(position) > self.position)
                    or (self.velocity > 0.0 and abs(velocity) > self.velocity)
                    or (self.acceleration > 0.0 and abs(acceleration) > self.acceleration))


@dataclass(frozen=True)
class SegmentTolerances:
    """JTC's ``SegmentTolerances``: per joint (controller order) along the path and at the
    goal, and the time past the end allowed to reach the goal (s)."""

    path: tuple[StateTolerance, ...]
    goal: tuple[StateTolerance, ...]
    goal_time_s: float = 0.0


def default_tolerances(trajectory_rad: Sequence[float], goal_rad: Sequence[float],
                       stopped_velocity: float, goal_time_s: float) -> SegmentTolerances:
    """From the ``constraints.*`` parameters (one value per joint), as JTC's
    ``get_segment_tolerances(params)``."""
    if len(trajectory_rad) != len(goal_rad):
        raise ValueError(f'constraints: {len(trajectory_rad)} trajectory and {len(goal_rad)} '
                         'goal tolerances; expected one of each per joint')
    return SegmentTolerances(tuple(StateTolerance(float(p)) for p in trajectory_rad),
                             tuple(StateTolerance(float(p), float(stopped_velocity))
                                   for p in goal_rad), float(goal_time_s))


def resolve_tolerance(default: float, value: float) -> float:
    """JTC's ``resolve_tolerance_source``: > 0 is the tolerance, −1 erases it (0: not
    checked), 0 keeps ``default``; any other negative value raises ValueError."""
    if value > 0.0:
        return float(value)
    if abs(value - ERASE) < _ERASE_EPSILON:
        return 0.0
    if value < 0.0 or math.isnan(value):
        raise ValueError(f'{value!r} is not a tolerance (> 0, 0 for the default or -1 to '
                         'erase it)')
    return float(default)


@dataclass(frozen=True)
class JointTolerance:
    """One ``control_msgs/JointTolerance`` as plain data."""

    name: str
    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 0.0


def goal_tolerances(defaults: SegmentTolerances, joints: Sequence[str],
                    path_tolerance: Sequence[JointTolerance],
                    goal_tolerance: Sequence[JointTolerance],
                    goal_time_tolerance_s: float) -> tuple[SegmentTolerances, str]:
    """The tolerances of one goal (JTC's ``get_segment_tolerances(default, goal, joints)``)
    and '' — or the defaults and why the goal's were not taken (a joint the controller does
    not have, an illegal value: JTC logs it and runs the goal with the defaults)."""
    try:
        goal_time = resolve_tolerance(defaults.goal_time_s, goal_time_tolerance_s)
    except ValueError as exc:
        return defaults, f'goal_time_tolerance: {exc}; the default tolerances apply'
    tables = {'path_tolerance': list(defaults.path), 'goal_tolerance': list(defaults.goal)}
    for field, given in (('path_tolerance', path_tolerance), ('goal_tolerance', goal_tolerance)):
        table = tables[field]
        for tolerance in given:
            if tolerance.name not in joints:
                return defaults, (f'{field}: joint {tolerance.name!r} is not a controller joint '
                                  f'{list(joints)!r}; the default tolerances apply')
            i = list(joints).index(tolerance.name)
            old = table[i]
            try:
                table[i] = StateTolerance(
                    resolve_tolerance(old.position, tolerance.position),
                    resolve_tolerance(old.velocity, tolerance.velocity),
                    resolve_tolerance(old.acceleration, tolerance.acceleration))
            except ValueError as exc:
                return defaults, (f'{field}[{tolerance.name!r}]: {exc}; the default tolerances '
                                  'apply')
    return SegmentTolerances(tuple(tables['path_tolerance']), tuple(tables['goal_tolerance']),
                             goal_time), ''


@dataclass(frozen=True)
class Verdict:
    """How a goal ended: a result code, JTC's error string (verbatim: clients match it) and
    which joints were out of tolerance by how much (for the log)."""

    code: int
    message: str
    detail: str = ''

    @property
    def succeeded(self) -> bool:
        return self.code == SUCCESSFUL


class GoalMonitor:
    """One accepted goal, judged tick by tick as JTC's ``update()`` does (module docstring).

    ``duration_ns`` is the last point's ``time_from_start``, ``stamp_ns`` the trajectory's
    ``header.stamp`` (0: it starts at the tick that takes it, the first :meth:`check`).
    """

    def __init__(self, tolerances: SegmentTolerances, duration_ns: int, stamp_ns: int = 0
                 ) -> None:
        self.tolerances = tolerances
        self.duration_ns = int(duration_ns)
        self.stamp_ns = int(stamp_ns)
        self.end_ns: int | None = None       # known from the first tick on
        self.verdict: Verdict | None = None

    def restart(self, duration_ns: int, stamp_ns: int = 0) -> None:
        """Another trajectory replaced the goal's (``~/joint_trajectory`` while the goal
        runs, as JTC's topic callback does): it is judged from its own first tick."""
        self.duration_ns, self.stamp_ns, self.end_ns = int(duration_ns), int(stamp_ns), None

    def check(self, now_ns: int, error_position: Sequence[float],
              error_velocity: Sequence[float] | None = None) -> Verdict | None:
        """The verdict at this tick (None: the goal goes on); once given it stays."""
        if self.verdict is not None:
            return self.verdict
        first = self.end_ns is None
        if first:
            self.end_ns = (self.stamp_ns or now_ns) + self.duration_ns
        assert self.end_ns is not None
        before_last_point = now_ns < self.end_ns
        n = len(error_position)
        velocity = error_velocity if error_velocity is not None else (0.0,) * n
        tolerances = self.tolerances
        if before_last_point or first:
            violated = [j for j in range(n)
                        if not tolerances.path[j].holds(error_position[j], velocity[j])]
            if violated:
                self.verdict = Verdict(PATH_TOLERANCE_VIOLATED,
                                       'Aborted due to path tolerance violation',
                                       _joints_text(violated, error_position, velocity))
                return self.verdict
        if before_last_point:
            return None
        outside = [j for j in range(n)
                   if not tolerances.goal[j].holds(error_position[j], velocity[j])]
        if not outside:
            self.verdict = Verdict(SUCCESSFUL, 'Goal successfully reached!')
            return self.verdict
        late_s = (now_ns - self.end_ns) / NS_PER_S
        if tolerances.goal_time_s != 0.0 and late_s > tolerances.goal_time_s:
            self.verdict = Verdict(GOAL_TOLERANCE_VIOLATED,
                                   f'Aborted due to goal_time_tolerance exceeding by '
                                   f'{late_s:f} seconds',
                                   _joints_text(outside, error_position, velocity))
            return self.verdict
        return None


def _joints_text(indices: Sequence[int], position: Sequence[float],
                 velocity: Sequence[float]) -> str:
    return ', '.join(f'joint {j}: position error {position[j]:.6g} rad, velocity error '
                     f'{velocity[j]:.6g} rad/s' for j in indices)
