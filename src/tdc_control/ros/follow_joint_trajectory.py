"""``~/follow_joint_trajectory`` (``control_msgs/action/FollowJointTrajectory``) on the
controller node, as joint_trajectory_controller (Jazzy) serves it.

A goal's trajectory goes to the loop exactly as a ``~/joint_trajectory`` message does
(``ControlLoop.receive_trajectory`` under the node's lock: checked now, started at the next
tick), so it is commanded the same; :mod:`tdc_control.reference.trajectory_goal` judges it
tick by tick.

- **Goal request** (executor): refused while the node is not active, when ``reference.mode``
  is not ``trajectory`` (the loop would not follow it), and — with ``invalid_goal: reject``, as
  JTC — when its trajectory is invalid (the reason logged, with its result code). With
  ``invalid_goal: abort`` an invalid goal is accepted and aborted at once with its result
  code (INVALID_GOAL, INVALID_JOINTS, OLD_HEADER_TIMESTAMP) and the reason as error_string.
- **Accepted**: the running goal, if any, ends ABORTED with INVALID_GOAL ("Current goal
  preempted by new incoming action.", JTC Jazzy); the trajectory is received by the loop; the
  goal's tolerances are the ``constraints.*`` parameters overridden by the goal's.
- **Each tick** (the joint_states thread, under the lock, after the command is out):
  the error θ_d − θ, θ̇_d − θ̇ checked (:class:`~tdc_control.reference.trajectory_goal.GoalMonitor`);
  an abort holds the measured position (a one-point trajectory, JTC's ``set_hold_position``).
- **Monitor timer** (executor, ``action_monitor_rate``, running only while a goal does, as
  JTC's goal timer): the latest feedback (desired, actual, error) is published and a verdict
  is delivered (SUCCEEDED, or ABORTED with PATH/GOAL_TOLERANCE_VIOLATED).
- **Cancel** of the running goal: it ends CANCELED and the measured position is held.
- **Deactivate**: the running goal ends ABORTED with INVALID_GOAL ("Current goal cancelled
  during deactivate transition.").

The goal handles are touched by the executor thread only; the tick thread writes plain data
under the lock, which the timer reads.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future

from tdc_control import interface
from tdc_control.loop.control_loop import ControlLoop
from tdc_control.loop.envelope import Sample
from tdc_control.params import Params
from tdc_control.reference import trajectory_goal as tg
from tdc_control.reference.generators import ReferenceSample
from tdc_control.reference.trajectory import (
    Rejection,
    Trajectory,
    TrajectoryPoint,
    check_trajectory,
)
from tdc_control.ros.stamps import stamp_to_ns
from tdc_control.ros.trajectory_msg import from_msg

PREEMPTED = 'Current goal preempted by new incoming action.'
DEACTIVATED = 'Current goal cancelled during deactivate transition.'


@dataclass
class _Goal:
    """One accepted goal: its handle, its monitor, what the timer delivers next."""

    handle: Any
    monitor: tg.GoalMonitor | None
    done: Future = field(default_factory=Future)
    verdict: tg.Verdict | None = None       # how it ended (set under the lock)
    status: str = 'abort'                  # succeed | abort | canceled, with the verdict
    feedback: tuple[int, ReferenceSample, np.ndarray, np.ndarray | None] | None = None
    finished: bool = False                 # the handle's state set, the result delivered


def _tolerance(msg: Any) -> tg.JointTolerance:
    return tg.JointTolerance(str(msg.name), float(msg.position), float(msg.velocity),
                             float(msg.acceleration))


class FollowJointTrajectoryServer:
    """The action server of ``node`` (module docstring). ``loop()`` and ``active()`` read the
    node's state; ``lock`` is the node's lock, ``log`` its logger."""

    def __init__(self, node: Any, lock: threading.Lock, loop: Callable[[], ControlLoop | None],
                 active: Callable[[], bool], params: Params, joints: tuple[str, ...]) -> None:
        from control_msgs.action import FollowJointTrajectory
        self._action = FollowJointTrajectory
        self._node = node
        self._lock = lock
        self._loop = loop
        self._active = active
        self.joints = joints
        self._defaults = tg.default_tolerances(
            self._per_joint(params['constraints.trajectory']),
            self._per_joint(params['constraints.goal']),
            float(params['constraints.stopped_velocity_tolerance']),
            float(params['constraints.goal_time']))
        self._log = node.get_logger()
        self._goal: _Goal | None = None            # the running goal
        self._ending: list[_Goal] = []             # ended, its handle not yet told
        self._accepted: dict[int, _Goal] = {}      # by id(handle), until its execute runs
        self._last_position: np.ndarray | None = None
        self._timer = node.create_timer(1.0 / float(params['action_monitor_rate']),
                                        self._on_timer)
        self._timer.cancel()
        self._server = ActionServer(
            node, FollowJointTrajectory, interface.FOLLOW_JOINT_TRAJECTORY,
            execute_callback=self._execute, goal_callback=self._on_goal,
            handle_accepted_callback=self._on_accepted, cancel_callback=self._on_cancel)

    def _per_joint(self, values: Any) -> list[float]:
        values = [float(v) for v in values]
        return values * len(self.joints) if len(values) == 1 else values

    # ------------------------------------------------------------------ executor side
    def _check(self, goal: Any) -> tuple[Trajectory, Rejection | None]:
        """The goal's trajectory and why it is refused (None: valid), under the lock."""
        trajectory = from_msg(goal.trajectory)
        loop = self._loop()
        assert loop is not None
        return trajectory, check_trajectory(trajectory, self.joints, loop.config.trajectory,
                                            loop.supervisor.last_ns)

    def _on_goal(self, goal: Any) -> GoalResponse:
        with self._lock:
            loop = self._loop()
            if not self._active() or loop is None:
                self._log.error("Can't accept new action goals. Controller is not running.")
                return GoalResponse.REJECT
            if loop.config.mode != 'trajectory':
                self._log.error(f'FollowJointTrajectory goal rejected: reference.mode is '
                                f'{loop.config.mode!r}; goals are followed in mode '
                                "'trajectory'")
                return GoalResponse.REJECT
            _, rejection = self._check(goal)
        if rejection is not None:
            code = tg.CODE_NAMES[tg.result_code(rejection)]
            if self._node.get_parameter('invalid_goal').value == 'reject':
                self._log.error(f'FollowJointTrajectory goal rejected ({code}): '
                                f'{rejection.message}')
                return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_accepted(self, handle: Any) -> None:
        goal = handle.request
        problem = ''
        with self._lock:
            loop = self._loop()
            trajectory, rejection = self._check(goal) if loop is not None else (None, None)
            if loop is None or trajectory is None or rejection is not None:
                # invalid (invalid_goal: abort), or the node was cleaned up meanwhile
                verdict = (tg.Verdict(tg.result_code(rejection), rejection.message)
                           if rejection is not None else
                           tg.Verdict(tg.INVALID_GOAL, 'Controller is not running.'))
                new = _Goal(handle, None, verdict=verdict)
                self._ending.append(new)
            else:
                if self._goal is not None:
                    self._end(self._goal, tg.Verdict(tg.INVALID_GOAL, PREEMPTED), 'abort')
                loop.receive_trajectory(trajectory)
                tolerances, problem = tg.goal_tolerances(
                    self._defaults, self.joints,
                    [_tolerance(t) for t in goal.path_tolerance],
                    [_tolerance(t) for t in goal.goal_tolerance],
                    stamp_to_ns(goal.goal_time_tolerance) * 1e-9)
                monitor = tg.GoalMonitor(tolerances, trajectory.points[-1].time_from_start_ns,
                                         trajectory.stamp_ns)
                new = self._goal = _Goal(handle, monitor)
        self._accepted[id(handle)] = new
        if problem:
            self._log.error(f'FollowJointTrajectory goal: {problem}')
        handle.execute()
        self._timer.reset()
        if new.verdict is not None or self._ending:
            self._on_timer()

    async def _execute(self, handle: Any) -> Any:
        goal = self._accepted.pop(id(handle))       # executor thread, as _on_accepted
        return await goal.done

    def _on_cancel(self, handle: Any) -> CancelResponse:
        with self._lock:
            goal = self._goal
            if goal is not None and goal.handle is handle:
                self._log.info('Canceling active action goal because cancel callback received.')
                self._end(goal, tg.Verdict(tg.SUCCESSFUL, ''), 'canceled')
                self._hold()
        return CancelResponse.ACCEPT

    def _on_timer(self) -> None:
        """Publish the running goal's feedback; tell the ended goals' handles."""
        with self._lock:
            running = self._goal
            feedback = running.feedback if running is not None else None
            ending, self._ending = self._ending, []
            idle = running is None
        if running is not None and feedback is not None:
            running.handle.publish_feedback(self._feedback(*feedback))
        for goal in ending:
            self._finish(goal)
        if idle:
            self._timer.cancel()

    def _feedback(self, stamp_ns: int, desired: ReferenceSample, position: np.ndarray,
                  velocity: np.ndarray | None) -> Any:
        msg = self._action.Feedback()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.joint_names = list(self.joints)
        msg.desired.positions = desired.position.tolist()
        if desired.velocity is not None:
            msg.desired.velocities = desired.velocity.tolist()
        if desired.acceleration is not None:
            msg.desired.accelerations = desired.acceleration.tolist()
        msg.actual.positions = position.tolist()
        msg.error.positions = (desired.position - position).tolist()
        if velocity is not None and desired.velocity is not None:
            msg.actual.velocities = velocity.tolist()
            msg.error.velocities = (desired.velocity - velocity).tolist()
        return msg

    def _finish(self, goal: _Goal) -> None:
        """Set the handle's final state and deliver the result (executor thread)."""
        if goal.finished:
            return
        goal.finished = True
        verdict = goal.verdict
        assert verdict is not None
        result = self._action.Result(error_code=verdict.code, error_string=verdict.message)
        handle = goal.handle
        if goal.status == 'canceled':
            handle.canceled()
        elif goal.status == 'succeed':
            handle.succeed()
            self._log.info('Goal reached, success!')
        else:
            handle.abort()
            self._log.warning(f'FollowJointTrajectory goal aborted '
                              f'({tg.CODE_NAMES.get(verdict.code, verdict.code)}): '
                              f'{verdict.message}' + (f' ({verdict.detail})'
                                                      if verdict.detail else ''))
        goal.done.set_result(result)

    # ------------------------------------------------------------------ under the lock
    def _end(self, goal: _Goal, verdict: tg.Verdict, status: str) -> None:
        """The goal ends with ``verdict``; the timer tells its handle."""
        goal.verdict, goal.status = verdict, status
        if self._goal is goal:
            self._goal = None
        self._ending.append(goal)

    def _hold(self) -> None:
        """Hold the last measured position from the next tick (JTC's set_hold_position)."""
        loop = self._loop()
        if loop is not None and self._last_position is not None:
            loop.receive_trajectory(Trajectory(self.joints, (
                TrajectoryPoint(0, tuple(self._last_position.tolist())),)))

    def on_tick(self, sample: Sample, reference: ReferenceSample | None) -> None:
        """After a tick's command (joint_states thread, under the lock): judge the goal."""
        self._last_position = sample.position
        goal = self._goal
        if goal is None or goal.monitor is None or reference is None:
            return
        goal.feedback = (sample.stamp_ns, reference, sample.position, sample.velocity)
        error_velocity = (None if sample.velocity is None or reference.velocity is None
                          else (reference.velocity - sample.velocity).tolist())
        verdict = goal.monitor.check(sample.stamp_ns,
                                     (reference.position - sample.position).tolist(),
                                     error_velocity)
        if verdict is None:
            return
        self._end(goal, verdict, 'succeed' if verdict.succeeded else 'abort')
        if not verdict.succeeded:
            self._hold()

    def on_trajectory(self, trajectory: Trajectory) -> None:
        """A ``~/joint_trajectory`` trajectory the loop took (under the lock): it replaces the
        goal's, which is judged on it from now on (as JTC)."""
        goal = self._goal
        if goal is not None and goal.monitor is not None:
            goal.monitor.restart(trajectory.points[-1].time_from_start_ns, trajectory.stamp_ns)

    def deactivate(self) -> None:
        """The node's deactivate (under the lock): the running goal ends ABORTED."""
        if self._goal is not None:
            self._end(self._goal, tg.Verdict(tg.INVALID_GOAL, DEACTIVATED), 'abort')

    def destroy(self) -> None:
        """Executor thread, outside the lock: end every goal, remove the server."""
        with self._lock:
            if self._goal is not None:
                self._end(self._goal, tg.Verdict(tg.INVALID_GOAL, DEACTIVATED), 'abort')
            ending, self._ending = self._ending, []
        for goal in ending:
            self._finish(goal)
        self._node.destroy_timer(self._timer)
        self._server.destroy()
