"""The ~/joint_trajectory reference against a model of joint_trajectory_controller
(test/support/jtc_model.py, written from JTC's source): the issue's cases, random
trajectories, and the per-tick step bound of the segment polynomials (ROS-free)."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.jtc_model import JtcModel, Msg, Point

from tdc_control.reference.trajectory import (
    REASONS,
    JointTrajectoryReference,
    Rejection,
    Started,
    Trajectory,
    TrajectoryOptions,
    TrajectoryPoint,
    check_trajectory,
)

MS = 1_000_000
PERIOD = MS
BASE = 5000 * 1_000_000_000          # the clock of the first tick (ns)
JOINTS = ('a', 'b', 'c')
# Where this package is stricter than JTC on purpose (README): JTC accepts these.
STRICTER = ('duplicate_joint_names', 'accelerations_without_velocities', 'non_finite',
            'position_limit')


def tick_time(k: int) -> int:
    return BASE + k * PERIOD


def to_ours(msg: Msg) -> Trajectory:
    return Trajectory(tuple(msg.joint_names), tuple(
        TrajectoryPoint(p.time_from_start, tuple(p.positions), tuple(p.velocities),
                        tuple(p.accelerations)) for p in msg.points), msg.stamp)


@dataclass
class Run:
    """θ_d per tick from both, the rejections of each reception, what started when."""

    ours: list[np.ndarray] = field(default_factory=list)
    ours_velocity: list[np.ndarray] = field(default_factory=list)
    ours_acceleration: list[np.ndarray] = field(default_factory=list)
    jtc: list[Point] = field(default_factory=list)
    measured: list[np.ndarray] = field(default_factory=list)
    rejected: dict[int, Rejection] = field(default_factory=dict)
    jtc_rejected: dict[int, str] = field(default_factory=dict)
    started: dict[int, Started] = field(default_factory=dict)
    # the model's trajectory at each tick one started: (time before, state before, start
    # time, points in the controller's order)
    jtc_starts: dict[int, tuple[int, Point, int, list[Point]]] = field(default_factory=dict)


def measured_state(k: int, previous: np.ndarray | None, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A plant that follows θ_d with a small, varying error (any deterministic input will do:
    both controllers get the same)."""
    j = np.arange(n)
    base = 0.1 * (j + 1) if previous is None else previous
    return base + 0.01 * np.sin(0.7 * k + j), 0.3 * np.cos(0.5 * k + j)


def run_both(joints: Sequence[str], options: TrajectoryOptions,
             receptions: Sequence[tuple[int, Msg]], n_ticks: int,
             velocity_state: bool = True) -> Run:
    """Tick both from tick 0 (activation: hold the measured position) to ``n_ticks``; a
    reception (k, msg) arrives after tick k−1 (the clock: t(k−1)) and starts at tick k; at
    k = 0 before the first tick (no clock yet here; JTC's: t(0))."""
    ours = JointTrajectoryReference(joints, options, PERIOD)
    jtc = JtcModel(list(joints), PERIOD, options.allow_partial_joints_goal,
                   options.allow_nonzero_velocity_at_trajectory_end,
                   options.interpolate_from_desired_state)
    run = Run()
    by_tick: dict[int, list[tuple[int, Msg]]] = {}
    for i, (k, msg) in enumerate(receptions):
        by_tick.setdefault(k, []).append((i, msg))
    previous: np.ndarray | None = None
    for k in range(n_ticks):
        position, velocity = measured_state(k, previous, len(joints))
        if k == 0:
            jtc.activate(position.tolist(), velocity.tolist() if velocity_state else [])
            ours.hold(position, tick_time(0))
        for i, msg in by_tick.get(k, []):
            clock = tick_time(k - 1) if k > 0 else None
            rejection = ours.receive(to_ours(msg), clock)
            if rejection is not None:
                run.rejected[i] = rejection
            if rejection is not None and rejection.reason in STRICTER:
                continue                     # refused on purpose: JTC is not given it
            error = jtc.topic_callback(copy.deepcopy(msg), tick_time(max(k - 1, 0)))
            if error is not None:
                run.jtc_rejected[i] = error
        result = ours.update(tick_time(k), position, velocity if velocity_state else None)
        if isinstance(result, Started):
            run.started[k] = result
        elif isinstance(result, Rejection):
            # received before the first tick, checked there (JTC: on reception, at t(0))
            assert k == 0 and len(by_tick[0]) == 1, result
            run.rejected[by_tick[0][0][0]] = result
        before = jtc.current_trajectory.trajectory_msg
        desired = copy.deepcopy(jtc.update(tick_time(k), position.tolist(),
                                           velocity.tolist() if velocity_state else []))
        model = jtc.current_trajectory
        if model.trajectory_msg is not before and model.trajectory_msg is not None:
            run.jtc_starts[k] = (model.time_before_traj_msg,
                                 copy.deepcopy(model.state_before_traj_msg),
                                 model.trajectory_start_time,
                                 copy.deepcopy(model.trajectory_msg.points))
        sample, status = ours.sample(tick_time(k))
        assert sample is not None and status in ('ok', 'done'), status
        run.ours.append(np.array(sample.position))
        run.ours_velocity.append(np.array(sample.velocity))
        run.ours_acceleration.append(np.array(sample.acceleration))
        run.jtc.append(desired)
        run.measured.append(position)
        previous = np.array(desired.positions)
    return run


def assert_same(run: Run, receptions: Sequence[tuple[int, Msg]]) -> None:
    """JTC's rejections are ours (ours also the stricter ones), θ_d, θ̇_d, θ̈_d equal."""
    for i in range(len(receptions)):
        ours = run.rejected.get(i)
        if ours is not None and ours.reason in STRICTER:
            continue
        assert (ours is None) == (i not in run.jtc_rejected), (i, ours, run.jtc_rejected.get(i))
    for k, (position, velocity, acceleration, jtc) in enumerate(zip(
            run.ours, run.ours_velocity, run.ours_acceleration, run.jtc)):
        np.testing.assert_allclose(position, jtc.positions, rtol=0, atol=1e-9,
                                   err_msg=f'θ_d at tick {k}')
        np.testing.assert_allclose(velocity, jtc.velocities, rtol=1e-9, atol=1e-9,
                                   err_msg=f'θ̇_d at tick {k}')
        np.testing.assert_allclose(acceleration, jtc.accelerations, rtol=1e-9, atol=1e-7,
                                   err_msg=f'θ̈_d at tick {k}')


def point(t_ms: float, positions: Sequence[float], velocities: Sequence[float] = (),
          accelerations: Sequence[float] = ()) -> Point:
    return Point(list(positions), list(velocities), list(accelerations), int(round(t_ms * MS)))


def quintic(names: Sequence[str], *points: tuple[float, float, float, float],
            stamp: int = 0) -> Msg:
    """Points (t_ms, p, v, a), the same for every joint offset by the joint's index."""
    return Msg(list(names), [point(t, [p + 0.1 * j for j in range(len(names))],
                                   [v] * len(names), [a] * len(names))
                             for t, p, v, a in points], stamp)


TWO = ('a', 'b')
DEFAULT = TrajectoryOptions()


# ---------------------------------------------------------------- the cases
@pytest.mark.parametrize('kind', ['linear', 'cubic', 'quintic'])
def test_future_stamp_moves_at_once_to_arrive_on_time(kind: str) -> None:
    fields = {'linear': 1, 'cubic': 2, 'quintic': 3}[kind]
    msg = Msg(list(TWO), [point(100, [0.5, -0.4], [0.0, 0.0][:2 * (fields > 1)],
                                [0.0, 0.0][:2 * (fields > 2)])], tick_time(200))
    run = run_both(TWO, DEFAULT, [(20, msg)], 330)
    assert_same(run, [(20, msg)])
    assert run.started[20].late_ns == 0
    np.testing.assert_allclose(run.ours[20], run.measured[20], atol=1e-12)   # from the state
    assert np.abs(run.ours[21] - run.ours[20]).max() > 0.0                   # moving at once
    np.testing.assert_allclose(run.ours[300], [0.5, -0.4], atol=1e-12)      # on time
    np.testing.assert_allclose(run.ours[329], [0.5, -0.4], atol=1e-12)      # held


def test_past_stamp_starts_from_the_state_now_without_a_step() -> None:
    # stamped 50 ms ago, first point 150 ms after the stamp: still ahead
    msg = quintic(TWO, (150, 0.6, 0.0, 0.0), (300, 0.2, 0.0, 0.0), stamp=tick_time(50 - 50))
    run = run_both(TWO, DEFAULT, [(50, msg)], 400)
    assert_same(run, [(50, msg)])
    np.testing.assert_allclose(run.ours[50], run.measured[50], atol=1e-12)
    steps = np.abs(np.diff(np.array(run.ours[50:]), axis=0)).max()
    assert steps < 0.02


def test_trajectory_already_under_way_is_joined_where_it_is_as_jtc() -> None:
    msg = quintic(TWO, (10, 0.6, 0.0, 0.0), (300, 0.2, 0.0, 0.0), stamp=tick_time(0))
    run = run_both(TWO, DEFAULT, [(100, msg)], 400)
    assert_same(run, [(100, msg)])
    assert run.started[100].late_ns == (100 - 10) * MS
    # JTC skips the part in the past: θ_d is the trajectory's own value at once
    assert abs(run.ours[100][0] - run.measured[100][0]) > 0.1


@pytest.mark.parametrize('from_desired', [False, True])
def test_replacement_mid_way_from_measured_or_desired_state(from_desired: bool) -> None:
    first = quintic(TWO, (400, 0.8, 0.0, 0.0))
    second = quintic(TWO, (300, -0.3, 0.0, 0.0))
    receptions = [(5, first), (205, second)]
    options = TrajectoryOptions(interpolate_from_desired_state=from_desired)
    run = run_both(TWO, options, receptions, 600)
    assert_same(run, receptions)
    assert set(run.started) == {5, 205}
    if from_desired:
        # from the last command: no step at the switch beyond a tick's motion
        switch = np.abs(run.ours[205] - run.ours[204]).max()
        typical = np.abs(run.ours[204] - run.ours[203]).max()
        assert switch < 3.0 * typical + 1e-6
    else:
        np.testing.assert_allclose(run.ours[205], run.measured[205], atol=1e-12)


def test_first_point_at_time_zero_is_output_on_the_first_tick() -> None:
    msg = quintic(TWO, (0, 0.25, 0.0, 0.0), (200, 0.5, 0.0, 0.0))
    run = run_both(TWO, DEFAULT, [(30, msg)], 300)
    assert_same(run, [(30, msg)])
    np.testing.assert_allclose(run.ours[30], [0.25, 0.35], atol=1e-12)


def test_reordered_and_partial_joints() -> None:
    msg = Msg(['c', 'a'], [point(100, [0.3, -0.2], [0.0, 0.0])])
    options = TrajectoryOptions(allow_partial_joints_goal=True)
    run = run_both(JOINTS, options, [(10, msg)], 200)
    assert_same(run, [(10, msg)])
    np.testing.assert_allclose(run.ours[150], [-0.2, run.measured[10][1], 0.3], atol=1e-12)
    refused = run_both(JOINTS, DEFAULT, [(10, msg)], 20)
    assert refused.rejected[0].reason == 'joint_count'


REJECTED = {
    'unknown_joint_extra': (Msg(['a', 'b', 'x'], [point(100, [0, 0, 0])]), 'joint_count'),
    'unknown_joint': (Msg(['a', 'x'], [point(100, [0, 0])]), 'unknown_joint'),
    'equal_times': (Msg(['a', 'b'], [point(100, [0.1, 0]), point(100, [0.7, 0])]),
                    'time_not_increasing'),
    'ended_in_past': (Msg(['a', 'b'], [point(20, [0.1, 0])], tick_time(10)), 'ended_in_past'),
    'nonzero_end_velocity': (Msg(['a', 'b'], [point(100, [0.1, 0], [0.5, 0])]),
                             'nonzero_end_velocity'),
    'velocities_longer': (Msg(['a', 'b'], [point(100, [0.1, 0], [0, 0, 0])]),
                          'length_mismatch'),
    'positions_missing': (Msg(['a', 'b'], [point(100, [])]), 'length_mismatch'),
    'no_points': (Msg(['a', 'b'], []), 'no_points'),
    'no_names': (Msg([], [point(100, [])]), 'joint_count'),
}


@pytest.mark.parametrize('case', sorted(REJECTED))
def test_jtc_rejections_are_ours_and_the_previous_trajectory_goes_on(case: str) -> None:
    bad, reason = REJECTED[case]
    good = quintic(TWO, (300, 0.5, 0.0, 0.0))
    receptions = [(5, good), (100, bad)]
    run = run_both(TWO, DEFAULT, receptions, 400)
    assert run.rejected[1].reason == reason
    assert set(run.rejected) == {1} and 1 in run.jtc_rejected
    assert_same(run, receptions)
    np.testing.assert_allclose(run.ours[399], [0.5, 0.6], atol=1e-12)   # the first one's end
    assert 'joint_trajectory' in run.rejected[1].message


@pytest.mark.parametrize('velocity', [1e-6, -2e-7, 1e-7, -1e-8])
def test_zero_end_velocity_means_within_float_epsilon(velocity: float) -> None:
    msg = Msg(['a', 'b'], [point(50, [0.1, 0.0], [0.0, velocity])])
    run = run_both(TWO, DEFAULT, [(5, msg)], 100)
    assert_same(run, [(5, msg)])
    assert bool(run.rejected) == (abs(velocity) > 1.1920928955078125e-07)


def test_options_allow_what_jtc_allows() -> None:
    msg = Msg(['a', 'b'], [point(100, [0.1, 0], [0.5, 0.0])])
    options = TrajectoryOptions(allow_nonzero_velocity_at_trajectory_end=True)
    run = run_both(TWO, options, [(5, msg)], 200)
    assert not run.rejected
    assert_same(run, [(5, msg)])
    assert run.ours_velocity[199][0] == 0.5          # JTC holds the last point as given
    partial = run_both(TWO, TrajectoryOptions(allow_partial_joints_goal=True),
                       [(5, Msg(['a', 'x'], [point(100, [0, 0])]))], 10)
    assert partial.rejected[0].reason == 'unknown_joint'


def test_stricter_than_jtc_where_jtc_would_command_nonsense() -> None:
    nan = Msg(['a', 'b'], [point(100, [math.nan, 0.0])])
    duplicate = Msg(['a', 'a'], [point(100, [0.3, 0.4])])
    acc_only = Msg(['a', 'b'], [point(100, [0.3, 0.4], [], [0.0, 0.0])])
    for msg, reason in ((nan, 'non_finite'), (duplicate, 'duplicate_joint_names'),
                        (acc_only, 'accelerations_without_velocities')):
        rejection = check_trajectory(to_ours(msg), TWO, DEFAULT, BASE)
        assert rejection is not None and rejection.reason == reason, rejection
        jtc = JtcModel(list(TWO), PERIOD)
        jtc.activate([0.1, 0.2], [0.0, 0.0])
        assert jtc.topic_callback(copy.deepcopy(msg), BASE) is None     # JTC takes it
        desired = jtc.update(BASE, [0.1, 0.2], [0.0, 0.0])
        if msg is acc_only:
            assert desired.positions == [0.0, 0.0]      # no interpolation branch: zeros
        if msg is nan:
            assert math.isnan(jtc.update(BASE + 50 * MS, [0.1, 0.2], [0.0, 0.0]).positions[0])
    assert set(STRICTER) < set(REASONS)


def test_a_point_outside_its_joints_range_is_refused_naming_joint_value_and_range() -> None:
    """trajectory_position_limits (by default the URDF's): every point's position of every
    named joint within its controller joint's range; the partial trajectory's joint is
    checked against its own range, not the one of its index in the message."""
    options = TrajectoryOptions(allow_partial_joints_goal=True, position_low=(-1.0, -0.5),
                                position_high=(1.0, 0.5))
    inside = Msg(['b', 'a'], [point(100, [0.5, -1.0]), point(200, [-0.5, 1.0])])
    assert check_trajectory(to_ours(inside), TWO, options, BASE) is None
    outside = Msg(['b', 'a'], [point(100, [0.5, 0.9]), point(200, [0.6, 0.9])])
    rejection = check_trajectory(to_ours(outside), TWO, options, BASE)
    assert rejection == Rejection('position_limit', 'joint_trajectory.points[1].positions: b '
                                  '0.6 rad is outside its range [-0.5, 0.5] rad '
                                  '(trajectory_position_limits)')
    assert check_trajectory(to_ours(outside), TWO, DEFAULT, BASE) is None     # no ranges


def test_joint_states_without_velocity_start_at_rest() -> None:
    msg = quintic(TWO, (200, 0.5, 0.0, 0.0))
    run = run_both(TWO, DEFAULT, [(10, msg)], 260, velocity_state=False)
    assert_same(run, [(10, msg)])


def test_received_before_the_first_tick_is_checked_there() -> None:
    ours = JointTrajectoryReference(TWO, DEFAULT, PERIOD)
    late = to_ours(Msg(['a', 'b'], [point(5, [0.1, 0.0])], BASE - 10 * MS))
    assert ours.receive(late, None) is None
    ours.hold(np.zeros(2), BASE)
    result = ours.update(BASE, np.zeros(2), None)
    assert isinstance(result, Rejection) and result.reason == 'ended_in_past'
    assert ours.sample(BASE)[0].position.tolist() == [0.0, 0.0]   # type: ignore[union-attr]


def test_accept_receives_and_starts_at_once() -> None:
    ours = JointTrajectoryReference(TWO, DEFAULT, PERIOD)
    ours.hold(np.array([0.1, 0.2]), BASE)
    moving = to_ours(Msg(['b', 'a'], [point(100, [0.5, 0.4], [0.0, 1.0])]))
    rejection = ours.accept(moving, BASE + MS, np.array([0.1, 0.2]), None)
    assert isinstance(rejection, Rejection) and rejection.reason == 'nonzero_end_velocity'
    assert ours.sample(BASE + 50 * MS)[0].position.tolist() == [0.1, 0.2]  # type: ignore
    started = ours.accept(to_ours(Msg(['b', 'a'], [point(100, [0.5, 0.4])])), BASE + MS,
                          np.array([0.1, 0.2]), None)
    assert started == Started(0)
    assert ours.sample(BASE + 101 * MS)[1] == 'done'
    np.testing.assert_allclose(ours.sample(BASE + 51 * MS)[0].position,  # type: ignore
                               [0.25, 0.35])                 # halfway, in the joints' order


def test_from_msg_reads_a_joint_trajectory_message() -> None:
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from tdc_control.ros.trajectory_msg import from_msg
    msg = JointTrajectory(joint_names=['b', 'a'])
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 5
    msg.points.append(JointTrajectoryPoint(positions=[1.0, 2.0], velocities=[0.0, 0.0],
                                           time_from_start=Duration(sec=1, nanosec=7)))
    data = from_msg(msg)
    assert data.stamp_ns == 12_000_000_005 and data.joint_names == ('b', 'a')
    assert data.points[0] == TrajectoryPoint(1_000_000_007, (1.0, 2.0), (0.0, 0.0), (), ())


# ---------------------------------------------------------------- random trajectories
FLOATS = {'p': (-2.0, 2.0), 'v': (-3.0, 3.0), 'a': (-30.0, 30.0)}
MUTATIONS = ('extra_joint', 'unknown_joint', 'equal_time', 'decreasing_time',
             'velocities_longer', 'accelerations_shorter', 'nan', 'duplicate', 'acc_no_vel',
             'no_points', 'ended_in_past')


@st.composite
def random_msg(draw: st.DrawFn, joints: Sequence[str], now: int, partial: bool,
               valid_only: bool, future_first_point: bool = False) -> Msg:
    names = list(draw(st.permutations(joints)))
    if partial:
        names = names[:draw(st.integers(1, len(names)))]
    n = len(names)
    kind = draw(st.sampled_from(['linear', 'cubic', 'quintic', 'mixed']))
    count = draw(st.integers(1, 4))
    first = draw(st.integers(1 if future_first_point else 0, 150 * MS))
    times = [first]
    for _ in range(count - 1):
        times.append(times[-1] + draw(st.integers(MS // 4, 150 * MS)))

    def values(what: str) -> list[float]:
        low, high = FLOATS[what]
        return [draw(st.floats(low, high)) for _ in range(n)]
    points = []
    for t in times:
        fields = {'linear': 1, 'cubic': 2, 'quintic': 3}.get(kind) or draw(st.integers(1, 3))
        points.append(Point(values('p'), values('v') if fields > 1 else [],
                            values('a') if fields > 2 else [], t))
    if points[-1].velocities and draw(st.booleans()):
        points[-1].velocities = [0.0] * n
    stamp = {'zero': 0, 'past': now - draw(st.integers(0, 200 * MS)),
             'future': now + draw(st.integers(1, 300 * MS))}[
        draw(st.sampled_from(['future', 'past', 'zero']))]
    if future_first_point and stamp and stamp + first <= now + PERIOD:
        # the first point after the tick that starts it (t(k) = now + PERIOD)
        stamp = now + PERIOD + 1 - first + draw(st.integers(0, 100 * MS))
    msg = Msg(names, points, stamp)
    if valid_only or draw(st.integers(0, 9)) < 6:
        return msg
    mutation = draw(st.sampled_from(MUTATIONS))
    if mutation == 'extra_joint':
        msg.joint_names.append('x')
        for p in msg.points:
            p.positions.append(0.0)
    elif mutation == 'unknown_joint':
        msg.joint_names[-1] = 'x'
    elif mutation == 'equal_time' and count > 1:
        msg.points[-1].time_from_start = msg.points[-2].time_from_start
    elif mutation == 'decreasing_time' and count > 1:
        msg.points[1].time_from_start = msg.points[0].time_from_start - 1
    elif mutation == 'velocities_longer':
        msg.points[0].velocities = msg.points[0].velocities + [0.0] * (n + 1 - len(
            msg.points[0].velocities))
    elif mutation == 'accelerations_shorter' and n > 1:
        msg.points[0].accelerations = [0.0] * (n - 1)
    elif mutation == 'nan':
        msg.points[-1].positions[0] = math.nan
    elif mutation == 'duplicate' and n > 1:
        msg.joint_names[1] = msg.joint_names[0]
    elif mutation == 'acc_no_vel':
        msg.points[0].velocities = []
        msg.points[0].accelerations = [0.0] * n
    elif mutation == 'no_points':
        msg.points = []
    elif mutation == 'ended_in_past':
        msg.stamp = now - times[-1] - draw(st.integers(1, 100 * MS))
    return msg


def scenario(data: st.DataObject, valid_only: bool, future_first_point: bool = False
             ) -> tuple[tuple[str, ...], TrajectoryOptions, list[tuple[int, Msg]], int]:
    joints = JOINTS[:data.draw(st.integers(1, 3), label='joints')]
    options = TrajectoryOptions(*(data.draw(st.booleans(), label=name) for name in (
        'allow_partial_joints_goal', 'allow_nonzero_velocity_at_trajectory_end',
        'interpolate_from_desired_state')))
    ticks = sorted(data.draw(st.lists(st.integers(0 if not future_first_point else 1, 400),
                                      min_size=1, max_size=3, unique=True), label='ticks'))
    receptions = [(k, data.draw(random_msg(joints, tick_time(max(k - 1, 0)),
                                           options.allow_partial_joints_goal, valid_only,
                                           future_first_point), label=f'msg{k}'))
                  for k in ticks]
    ends = [((msg.stamp or tick_time(k)) + msg.points[-1].time_from_start - BASE) // PERIOD
            for k, msg in receptions if msg.points]
    return joints, options, receptions, max([ticks[-1], *ends]) + 30   # and the hold after


SETTINGS = settings(max_examples=100, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@SETTINGS
@given(st.data())
def test_random_trajectories_equal_jtc_at_every_tick(data: st.DataObject) -> None:
    joints, options, receptions, n_ticks = scenario(data, valid_only=False)
    run = run_both(joints, options, receptions, n_ticks)
    assert_same(run, receptions)


def speed_bound(a: Point, b: Point, duration_s: float) -> np.ndarray:
    """max |ṗ| over the segment a → b, bounded by Σ i·|c_i|·T^(i−1) of the polynomial that
    meets what both ends give (solved here, not with JTC's formulas)."""
    order = 1 + 2 * (bool(a.velocities) and bool(b.velocities)) + 2 * (
        bool(a.velocities) and bool(b.velocities) and bool(a.accelerations)
        and bool(b.accelerations))
    bounds = []
    for j in range(len(a.positions)):
        rows, rhs = [], []
        for tau, state in ((0.0, a), (duration_s, b)):
            for derivative, values in enumerate((state.positions, state.velocities,
                                                 state.accelerations)[:(order + 1) // 2]):
                rows.append([math.factorial(i) / math.factorial(i - derivative)
                             * tau ** (i - derivative) if i >= derivative else 0.0
                             for i in range(order + 1)])
                rhs.append(values[j])
        c = np.linalg.solve(np.array(rows), np.array(rhs))
        bounds.append(sum(i * abs(c[i]) * duration_s ** (i - 1) for i in range(1, order + 1)))
    return np.array(bounds)


def step_bound(start_time: int, start: Point, start_ns: int, points: list[Point],
               t_a: int, t_b: int) -> np.ndarray:
    """Bound of |θ_d(t_b) − θ_d(t_a)|: Σ over the segments overlapping [t_a, t_b] of the
    overlap (s) × the segment's speed bound."""
    knots = [(start_time, start)] + [(start_ns + p.time_from_start, p) for p in points]
    total = np.zeros(len(start.positions))
    for (ta, a), (tb, b) in zip(knots, knots[1:]):
        overlap = min(tb, t_b) - max(ta, t_a)
        if overlap > 0 and tb > ta:
            total += overlap / 1e9 * speed_bound(a, b, (tb - ta) / 1e9)
    return total


@SETTINGS
@given(st.data())
def test_theta_d_steps_no_more_than_the_segment_polynomials(data: st.DataObject) -> None:
    joints, options, receptions, n_ticks = scenario(data, valid_only=True,
                                                    future_first_point=True)
    run = run_both(joints, options, receptions, n_ticks)
    assert not run.rejected or all(r.reason in ('nonzero_end_velocity',)
                                   for r in run.rejected.values())
    assert_same(run, receptions)
    assert set(run.jtc_starts) == set(run.started) | {0}
    segments = run.jtc_starts[0]
    for k in range(1, n_ticks):
        previous_segments = segments
        segments = run.jtc_starts.get(k, segments)
        step = np.abs(run.ours[k] - run.ours[k - 1])
        bound = step_bound(*segments, tick_time(k - 1), tick_time(k))
        if k in run.started:
            if not options.interpolate_from_desired_state:
                # from the measured state: θ_d steps by the tracking error, no more
                np.testing.assert_allclose(run.ours[k], run.measured[k], atol=1e-12)
                continue
            # from the last command: the old trajectory's motion over the tick, then the new
            bound = bound + step_bound(*previous_segments, tick_time(k - 1), tick_time(k))
        assert (step <= bound + 1e-9).all(), (k, step, bound)
