"""``~/follow_joint_trajectory`` against a lockstep plant, as joint_trajectory_controller serves
it: success within the goal tolerance, every result code, cancel, preemption, feedback, and
the same commands as the same trajectory sent on ``~/joint_trajectory``."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from support.control_msgs import requires_control_msgs
from support.ros import CONFIG, Client, Processes, module_ros_env
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from tdc_control.commands.live_run import run_live
from tdc_control.reference import trajectory_goal as tg

__all__ = ['module_ros_env']
pytestmark = [pytest.mark.ros, requires_control_msgs]

ACTION = '/tdc_controller/follow_joint_trajectory'
S = 1_000_000_000


def duration(seconds: float) -> Duration:
    sec, nanosec = divmod(int(round(seconds * S)), S)
    return Duration(sec=sec, nanosec=nanosec)


def trajectory(points: list[tuple[float, float]], joint: str = 'joint1',
               stamp_ns: int = 0) -> JointTrajectory:
    """(time_from_start s, position rad) points, velocities and accelerations 0 at each."""
    msg = JointTrajectory(joint_names=[joint])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, S)
    for t, q in points:
        msg.points.append(JointTrajectoryPoint(positions=[q], velocities=[0.0],
                                               accelerations=[0.0],
                                               time_from_start=duration(t)))
    return msg


def tolerance(position: float = 0.0, velocity: float = 0.0) -> Any:
    from control_msgs.msg import JointTolerance
    return JointTolerance(name='joint1', position=position, velocity=velocity)


class Rig:
    """Controller (trajectory mode) and lockstep plant, an action client beside them."""

    def __init__(self, env: dict[str, str], log_dir: Path) -> None:
        from control_msgs.action import FollowJointTrajectory
        from rclpy.action import ActionClient
        self.action = FollowJointTrajectory
        self.procs = Processes(env, log_dir)
        self.client = Client(env, record=('states',))
        self.actions = ActionClient(self.client.node, FollowJointTrajectory, ACTION)
        from control_msgs.msg import JointTrajectoryControllerState
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self.jtc_states: list[Any] = []
        self.client.node.create_subscription(
            JointTrajectoryControllerState, '/tdc_controller/controller_state',
            self.jtc_states.append, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                         {'reference.mode': 'trajectory', 'state_publish_every': 1})
        assert self.actions.wait_for_server(timeout_sec=30.0), self.procs.log('controller')
        assert self.client.spin_until(
            lambda: self.client.state_sub.get_publisher_count() > 0, 30.0)
        self.procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                         {'mode': 'lockstep', 'duration': 0.0, 'wait_for_subscribers': 1})
        assert self.client.spin_until(lambda: len(self.client.states) > 200, 30.0), \
            self.procs.log('plant') + self.procs.log('controller')

    def now_s(self) -> float:
        return float(self.client.states[-1]['stamp'][0])

    def position(self) -> float:
        return float(self.client.states[-1]['position'][0])

    def send(self, goal_trajectory: JointTrajectory, feedback: list[Any] | None = None,
             **fields: Any) -> Any:
        """Send a goal; its goal handle (accepted or not)."""
        goal = self.action.Goal(trajectory=goal_trajectory, **fields)
        future = self.actions.send_goal_async(
            goal, feedback_callback=None if feedback is None else feedback.append)
        assert self.client.spin_until(future.done, 30.0), 'no goal response'
        return future.result()

    def result(self, handle: Any, timeout: float = 60.0) -> Any:
        """(status, result) of an accepted goal."""
        future = handle.get_result_async()
        assert self.client.spin_until(future.done, timeout), self.procs.log('controller')
        return future.result().status, future.result().result

    def close(self) -> None:
        try:
            self.actions.destroy()
            self.client.close()
        finally:
            self.procs.kill_all()


@pytest.fixture(scope='module')
def rig(module_ros_env: dict[str, str], tmp_path_factory: pytest.TempPathFactory
        ) -> Iterator[Rig]:
    rig = Rig(module_ros_env, tmp_path_factory.mktemp('fjt'))
    try:
        yield rig
    finally:
        rig.close()


def status_name(status: int) -> str:
    from action_msgs.msg import GoalStatus
    return {GoalStatus.STATUS_SUCCEEDED: 'succeeded', GoalStatus.STATUS_ABORTED: 'aborted',
            GoalStatus.STATUS_CANCELED: 'canceled'}.get(status, str(status))


def test_a_goal_succeeds_within_its_goal_tolerance_with_feedback(rig: Rig) -> None:
    start = rig.position()
    feedback: list[Any] = []
    handle = rig.send(trajectory([(0.5, start + 0.1), (1.0, start + 0.2)]), feedback,
                      goal_tolerance=[tolerance(position=0.01)])
    assert handle.accepted
    status, result = rig.result(handle)
    assert (status_name(status), result.error_code) == ('succeeded', tg.SUCCESSFUL), result
    assert result.error_string == 'Goal successfully reached!'
    # the error when it succeeded: within goal_tolerance (JTC's test, on its own feedback)
    assert feedback, 'no feedback while the goal ran'
    last = feedback[-1].feedback
    assert list(last.joint_names) == ['joint1']
    assert len(last.desired.positions) == len(last.actual.positions) == 1
    assert last.error.positions[0] == pytest.approx(last.desired.positions[0]
                                                    - last.actual.positions[0], abs=1e-15)
    rig.client.spin_for(0.2)
    final = rig.client.states[-1]
    assert abs(final['reference'][0] - (start + 0.2)) < 1e-12      # holds the last point
    assert abs(final['error'][0]) <= 0.01
    # ~/controller_state (control_msgs) says what ~/law_state says, for the same tick
    law = {round(float(s['stamp'][0]) * 1e9): s for s in rig.client.states}
    assert rig.jtc_states, 'no control_msgs ~/controller_state'
    checked = 0
    for msg in rig.jtc_states:
        tick = law.get(msg.header.stamp.sec * S + msg.header.stamp.nanosec)
        if tick is None:
            continue
        checked += 1
        assert list(msg.joint_names) == ['joint1']
        assert (msg.reference.positions[0], msg.feedback.positions[0], msg.error.positions[0],
                msg.output.effort[0]) == (tick['reference'][0], tick['position'][0],
                                          tick['error'][0], tick['effort'][0])
        assert len(msg.feedback.velocities) == len(msg.reference.velocities) == 1
    assert checked >= 1


def test_a_path_error_beyond_path_tolerance_aborts_and_holds(rig: Rig) -> None:
    start = rig.position()
    handle = rig.send(trajectory([(2.0, start + 0.3)]),
                      path_tolerance=[tolerance(position=1e-7)])
    assert handle.accepted
    status, result = rig.result(handle)
    assert (status_name(status), result.error_code) == ('aborted',
                                                        tg.PATH_TOLERANCE_VIOLATED), result
    assert result.error_string == 'Aborted due to path tolerance violation'
    rig.client.spin_for(0.3)
    held = [s['reference'][0] for s in rig.client.states[-50:]]
    assert max(held) - min(held) == 0.0, 'θ_d does not hold after the abort'
    assert abs(held[-1] - (start + 0.3)) > 0.1, 'the trajectory went on'


def test_outside_goal_tolerance_after_goal_time_is_goal_tolerance_violated(rig: Rig) -> None:
    start = rig.position()
    handle = rig.send(trajectory([(0.3, start - 0.05)]),
                      goal_tolerance=[tolerance(position=1e-13)],
                      goal_time_tolerance=duration(0.02))
    assert handle.accepted
    status, result = rig.result(handle)
    assert (status_name(status), result.error_code) == ('aborted',
                                                        tg.GOAL_TOLERANCE_VIOLATED), result
    assert result.error_string.startswith('Aborted due to goal_time_tolerance exceeding by')


def test_query_state_samples_the_running_goal_as_jtc(rig: Rig) -> None:
    """~/query_state (control_msgs/srv/QueryTrajectoryState) while a 30 s goal runs: a time
    inside it is its desired state, one past its end fails as JTC's does."""
    from control_msgs.srv import QueryTrajectoryState
    client = rig.client.node.create_client(QueryTrajectoryState, '/tdc_controller/query_state')
    assert client.wait_for_service(timeout_sec=30.0), rig.procs.log('controller')

    def ask(time_s: float) -> Any:
        request = QueryTrajectoryState.Request()
        request.time.sec, request.time.nanosec = divmod(int(round(time_s * S)), S)
        future = client.call_async(request)
        assert rig.client.spin_until(future.done, 30.0), 'no query_state response'
        return future.result()
    start = rig.position()
    feedback: list[Any] = []
    handle = rig.send(trajectory([(30.0, start + 0.3)]), feedback)
    assert handle.accepted
    try:
        # the goal runs once its feedback comes (its trajectory started at a tick)
        assert rig.client.spin_until(lambda: len(feedback) > 0, 30.0), 'no feedback'
        now = rig.now_s()
        inside = ask(now + 15.0)
        assert inside.success, inside.message
        assert list(inside.name) == ['joint1'] and len(inside.velocity) == 1
        assert start < inside.position[0] < start + 0.3, (start, inside.position)
        after = ask(now + 100.0)
        assert not after.success and 'end time' in after.message, after
    finally:
        cancel = handle.cancel_goal_async()
        rig.client.spin_until(cancel.done, 30.0)
        rig.result(handle)
        rig.client.node.destroy_client(client)


def test_invalid_goals_are_rejected_as_jtc_rejects_them(rig: Rig) -> None:
    handle = rig.send(trajectory([(1.0, 0.0)], joint='elbow'))
    assert not handle.accepted
    assert 'goal rejected (INVALID_JOINTS)' in rig.procs.log('controller')


def test_a_goal_outside_the_position_limits_is_rejected_naming_the_point(rig: Rig) -> None:
    """trajectory_position_limits (a robot_description's ranges by default) set at run time:
    a goal with a point outside is INVALID_GOAL, the log naming point, joint, value, range."""
    results = rig.client.set_parameters({'trajectory_position_limits': [-0.5, 0.5]})
    assert all(r.successful for r in results), [r.reason for r in results]
    try:
        applied_at = rig.now_s()
        assert rig.client.spin_until(lambda: rig.now_s() > applied_at + 0.01, 30.0)
        handle = rig.send(trajectory([(0.5, 0.2), (1.0, 0.8)]))
        assert not handle.accepted
        log = rig.procs.log('controller')
        assert 'goal rejected (INVALID_GOAL)' in log, log
        assert ('points[1].positions: joint1 0.8 rad is outside its range [-0.5, 0.5] rad'
                in log), log
    finally:
        rig.client.set_parameters({'trajectory_position_limits': [-math.inf, math.inf]})


def test_invalid_goals_abort_with_their_result_codes_when_asked(rig: Rig) -> None:
    results = rig.client.set_parameters({'invalid_goal': 'abort'})
    assert all(r.successful for r in results), [r.reason for r in results]
    try:
        assert rig.client.spin_until(lambda: rig.now_s() > 0.5, 30.0)
        old = trajectory([(0.1, 0.0)], stamp_ns=1)             # ended at 0.1 s
        not_increasing = trajectory([(0.5, 0.0), (0.5, 0.1)])
        for goal_trajectory, code in ((trajectory([(1.0, 0.0)], joint='elbow'),
                                       tg.INVALID_JOINTS),
                                      (old, tg.OLD_HEADER_TIMESTAMP),
                                      (not_increasing, tg.INVALID_GOAL)):
            handle = rig.send(goal_trajectory)
            assert handle.accepted
            status, result = rig.result(handle)
            assert (status_name(status), result.error_code) == ('aborted', code), result
            assert result.error_string
    finally:
        rig.client.set_parameters({'invalid_goal': 'reject'})


def test_cancel_ends_the_goal_canceled_and_holds_position(rig: Rig) -> None:
    start = rig.position()
    feedback: list[Any] = []
    handle = rig.send(trajectory([(5.0, start + 0.4)]), feedback)
    assert handle.accepted
    assert rig.client.spin_until(lambda: len(feedback) >= 2, 30.0)
    cancel = handle.cancel_goal_async()
    assert rig.client.spin_until(cancel.done, 30.0)
    status, _ = rig.result(handle)
    assert status_name(status) == 'canceled'
    rig.client.spin_for(0.3)
    held = [s['reference'][0] for s in rig.client.states[-50:]]
    assert max(held) - min(held) == 0.0, 'θ_d does not hold after the cancel'
    assert abs(held[-1] - (start + 0.4)) > 0.1


def test_a_new_goal_preempts_the_running_one(rig: Rig) -> None:
    start = rig.position()
    first = rig.send(trajectory([(5.0, start + 0.4)]))
    assert first.accepted
    rig.client.spin_for(0.2)
    second = rig.send(trajectory([(0.5, start)]), goal_tolerance=[tolerance(position=0.01)])
    assert second.accepted
    status, result = rig.result(first)
    assert (status_name(status), result.error_code) == ('aborted', tg.INVALID_GOAL)
    assert result.error_string == 'Current goal preempted by new incoming action.'
    status, result = rig.result(second)
    assert (status_name(status), result.error_code) == ('succeeded', tg.SUCCESSFUL), result


def test_a_goal_commands_what_the_same_joint_trajectory_commands(
        ros_env: dict[str, str]) -> None:
    """Received before the first tick, both start at it: lockstep makes the runs equal (a
    domain of its own: the module's rig is still running)."""
    from control_msgs.action import FollowJointTrajectory
    from rclpy.action import ActionClient
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    sent = trajectory([(0.4, 0.1), (0.8, -0.05), (1.2, 0.0)])
    overrides = {'reference.mode': 'trajectory'}
    outcome: dict[str, Any] = {}

    def by_topic(collector: Any) -> None:
        publisher = collector.node.create_publisher(
            JointTrajectory, '/tdc_controller/joint_trajectory',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        assert collector.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0)
        publisher.publish(sent)
        collector.spin_until(lambda: False, 0.5)

    def by_goal(collector: Any) -> None:
        client = ActionClient(collector.node, FollowJointTrajectory, ACTION)
        assert client.wait_for_server(timeout_sec=20.0)
        future = client.send_goal_async(FollowJointTrajectory.Goal(trajectory=sent))
        assert collector.spin_until(future.done, 20.0) and future.result().accepted
        outcome['result'] = future.result().get_result_async()
        outcome['client'] = client

    topic = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 1.5,
                     env=ros_env, controller_overrides=overrides, prepare=by_topic)
    goal = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 1.5,
                    env=ros_env, controller_overrides=overrides, prepare=by_goal)
    assert len(topic.result.time_s) == len(goal.result.time_s) == 1500
    assert np.abs(topic.result.reference).max() > 0.09        # it followed the trajectory
    assert np.array_equal(goal.result.reference, topic.result.reference)
    assert np.array_equal(goal.result.effort, topic.result.effort)
    result = outcome['result']
    assert result.done(), goal.logs.get('controller', '')
    assert result.result().result.error_code == tg.SUCCESSFUL
