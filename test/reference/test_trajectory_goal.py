"""FollowJointTrajectory goals as joint_trajectory_controller judges them, without DDS:
result codes of refused trajectories, tolerance resolution, and the tick-by-tick verdict."""

from __future__ import annotations

import pytest

from tdc_control.reference import trajectory_goal as tg
from tdc_control.reference.trajectory import (
    REASONS,
    Trajectory,
    TrajectoryOptions,
    TrajectoryPoint,
    check_trajectory,
)

JOINTS = ('a', 'b')
S = 1_000_000_000


def point(t_s: float, *positions: float, velocities: tuple[float, ...] = ()) -> TrajectoryPoint:
    return TrajectoryPoint(int(round(t_s * S)), tuple(positions), velocities)


@pytest.mark.parametrize('trajectory, code', [
    (Trajectory(('a',), (point(1.0, 0.0),)), tg.INVALID_JOINTS),                  # joint_count
    (Trajectory(('a', 'c'), (point(1.0, 0.0, 0.0),)), tg.INVALID_JOINTS),         # unknown
    (Trajectory(('a', 'a'), (point(1.0, 0.0, 0.0),)), tg.INVALID_JOINTS),         # duplicate
    (Trajectory(JOINTS, (point(1.0, 0.0, 0.0),), stamp_ns=2 * S), tg.OLD_HEADER_TIMESTAMP),
    (Trajectory(JOINTS, ()), tg.INVALID_GOAL),                                     # no points
    (Trajectory(JOINTS, (point(1.0, 0.0),)), tg.INVALID_GOAL),                     # lengths
    (Trajectory(JOINTS, (point(1.0, 0.0, 0.0), point(1.0, 1.0, 1.0))), tg.INVALID_GOAL),
    (Trajectory(JOINTS, (point(1.0, 0.0, 0.0, velocities=(1.0, 0.0)),)), tg.INVALID_GOAL),
])
def test_each_refused_trajectory_has_the_result_code_of_its_reason(
        trajectory: Trajectory, code: int) -> None:
    rejection = check_trajectory(trajectory, JOINTS, TrajectoryOptions(), now_ns=10 * S)
    assert rejection is not None
    assert tg.result_code(rejection) == code


def test_every_code_given_to_a_reason_names_a_known_reason() -> None:
    assert set(tg.REASON_CODES) <= set(REASONS)
    assert set(tg.REASON_CODES.values()) == {tg.INVALID_JOINTS, tg.OLD_HEADER_TIMESTAMP}


@pytest.mark.parametrize('value, expected', [(0.3, 0.3), (0.0, 0.5), (-1.0, 0.0)])
def test_resolve_tolerance_overrides_keeps_or_erases_the_default(value: float,
                                                                 expected: float) -> None:
    assert tg.resolve_tolerance(0.5, value) == expected


@pytest.mark.parametrize('value', [-0.5, -2.0, float('nan')])
def test_resolve_tolerance_refuses_other_negative_values(value: float) -> None:
    with pytest.raises(ValueError, match='not a tolerance'):
        tg.resolve_tolerance(0.5, value)


DEFAULTS = tg.default_tolerances([0.1, 0.2], [0.01, 0.02], 0.05, 1.5)


def test_default_tolerances_come_from_the_constraints_parameters() -> None:
    assert DEFAULTS.path == (tg.StateTolerance(0.1), tg.StateTolerance(0.2))
    assert DEFAULTS.goal == (tg.StateTolerance(0.01, 0.05), tg.StateTolerance(0.02, 0.05))
    assert DEFAULTS.goal_time_s == 1.5


def test_goal_tolerances_override_per_joint_by_name() -> None:
    tolerances, problem = tg.goal_tolerances(
        DEFAULTS, JOINTS, [tg.JointTolerance('b', position=0.4, velocity=-1.0)],
        [tg.JointTolerance('a', position=-1.0), tg.JointTolerance('b', velocity=0.3)], 0.0)
    assert problem == ''
    assert tolerances.path == (tg.StateTolerance(0.1), tg.StateTolerance(0.4, 0.0))
    assert tolerances.goal == (tg.StateTolerance(0.0, 0.05), tg.StateTolerance(0.02, 0.3))
    assert tolerances.goal_time_s == 1.5            # 0 in the goal: the default


@pytest.mark.parametrize('path, goal_time, said', [
    ([tg.JointTolerance('c', position=0.4)], 0.0, "joint 'c' is not a controller joint"),
    ([tg.JointTolerance('a', position=-0.4)], 0.0, "path_tolerance['a']"),
    ([], -3.0, 'goal_time_tolerance'),
])
def test_an_illegal_goal_tolerance_falls_back_to_the_defaults(
        path: list[tg.JointTolerance], goal_time: float, said: str) -> None:
    tolerances, problem = tg.goal_tolerances(DEFAULTS, JOINTS, path, [], goal_time)
    assert tolerances is DEFAULTS
    assert said in problem and 'default tolerances apply' in problem


def monitor(path: float = 0.1, goal: float = 0.01, stopped: float = 0.0, goal_time: float = 0.5,
            duration_s: float = 1.0, stamp_ns: int = 0) -> tg.GoalMonitor:
    tolerances = tg.default_tolerances([path] * 2, [goal] * 2, stopped, goal_time)
    return tg.GoalMonitor(tolerances, int(duration_s * S), stamp_ns)


def test_a_goal_within_tolerance_succeeds_at_the_last_points_time_not_before() -> None:
    m = monitor()
    assert m.check(10 * S, [0.05, -0.05]) is None          # first tick: end = 11 s
    assert m.end_ns == 11 * S
    assert m.check(11 * S - 1, [0.005, 0.0]) is None        # within the goal tolerance, early
    verdict = m.check(11 * S, [0.005, 0.0])
    assert verdict == tg.Verdict(tg.SUCCESSFUL, 'Goal successfully reached!')
    assert m.check(12 * S, [5.0, 5.0]) is verdict           # once given, it stays


def test_a_path_error_beyond_the_path_tolerance_aborts_while_moving() -> None:
    m = monitor()
    assert m.check(0, [0.09, 0.0]) is None
    verdict = m.check(S // 2, [0.0, -0.11])
    assert verdict is not None and verdict.code == tg.PATH_TOLERANCE_VIOLATED
    assert verdict.message == 'Aborted due to path tolerance violation'
    assert 'joint 1' in verdict.detail


def test_the_path_tolerance_is_checked_on_the_first_tick_even_past_the_end() -> None:
    m = monitor(stamp_ns=S, duration_s=1.0)         # ended at 2 s, first tick at 3 s
    verdict = m.check(3 * S, [0.2, 0.0])
    assert verdict is not None and verdict.code == tg.PATH_TOLERANCE_VIOLATED


def test_after_the_end_the_path_tolerance_no_longer_applies() -> None:
    m = monitor(goal_time=0.0)
    m.check(0, [0.0, 0.0])
    assert m.check(2 * S, [0.5, 0.0]) is None               # outside the goal: waits


def test_outside_the_goal_tolerance_past_goal_time_is_goal_tolerance_violated() -> None:
    m = monitor(goal_time=0.5)
    m.check(0, [0.0, 0.0])
    assert m.check(S + S // 2, [0.02, 0.0]) is None          # 0.5 s late: not yet past
    verdict = m.check(S + S // 2 + 1, [0.02, 0.0])
    assert verdict is not None and verdict.code == tg.GOAL_TOLERANCE_VIOLATED
    assert verdict.message.startswith('Aborted due to goal_time_tolerance exceeding by 0.5')


def test_with_goal_time_zero_a_goal_outside_its_tolerance_waits_for_it() -> None:
    m = monitor(goal_time=0.0)
    m.check(0, [0.0, 0.0])
    assert m.check(100 * S, [0.02, 0.0]) is None
    assert m.check(101 * S, [0.0, 0.0]) == tg.Verdict(tg.SUCCESSFUL,
                                                      'Goal successfully reached!')


def test_the_stopped_velocity_tolerance_holds_success_back_while_moving() -> None:
    m = monitor(stopped=0.01, goal_time=0.0)
    m.check(0, [0.0, 0.0], [0.0, 0.0])
    assert m.check(S, [0.0, 0.0], [0.0, 0.02]) is None
    assert m.check(S + 1, [0.0, 0.0], [0.0, 0.005]) is not None


def test_a_replacing_trajectory_is_judged_from_its_own_first_tick() -> None:
    m = monitor(duration_s=1.0)
    m.check(0, [0.0, 0.0])
    m.restart(int(2.0 * S))
    assert m.check(S, [0.0, 0.0]) is None                   # new end: 3 s
    assert m.end_ns == 3 * S
    assert m.check(3 * S, [0.0, 0.0]) is not None


def test_a_zero_tolerance_is_not_checked() -> None:
    m = monitor(path=0.0, goal=0.0, goal_time=0.0)
    m.check(0, [9.0, 9.0])
    assert m.check(S, [9.0, 9.0]) == tg.Verdict(tg.SUCCESSFUL, 'Goal successfully reached!')
