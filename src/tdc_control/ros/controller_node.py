"""``tdc_controller``: :class:`tdc_control.loop.control_loop.ControlLoop` on ROS 2 topics.

What this node maps (the loop decides everything else):

- ``joint_states`` (sensor_msgs/JointState) → :class:`~tdc_control.loop.envelope.Sample` in the
  ``joints`` order, matched by name (any order, extra joints ignored), or
  :class:`~tdc_control.loop.envelope.Rejected` (missing joint, duplicate names, mismatched array
  lengths, non-finite, bytes that are not a well-formed message); one message is one tick,
  and the loop checks the values (inside ``envelope.*``). Taken as serialized CDR and
  decoded by :class:`~tdc_control.ros.raw_cdr.decode.JointStateDecoder` (a layout cached per name
  list; anything new or malformed parsed and validated in full;
  :mod:`tdc_control.ros.joint_state_samples`), the command written by
  :class:`~tdc_control.ros.raw_cdr.encode.EffortCommandEncoder` into one preallocated message
  (:mod:`tdc_control.ros.controller_outputs`, as the messages below);
- the tick's effort → one ``effort_commands`` message (``command_type``: JointState stamped
  with the state it answers, or Float64MultiArray in ``joints`` order), then (every
  ``state_publish_every``) one ``~/controller_state`` — control_msgs/JointTrajectoryController
  State as joint_trajectory_controller publishes it (:mod:`tdc_control.ros.controller_state`),
  the state layout where control_msgs is missing — and one ``~/law_state``, the law's
  internals (:mod:`tdc_control.state_layout`); no effort, no message;
- ``~/query_state`` (control_msgs/srv/QueryTrajectoryState, where control_msgs is here):
  :mod:`tdc_control.ros.query_state`;
- ``~/follow_joint_trajectory`` (control_msgs/action/FollowJointTrajectory, where control_msgs
  is here): :mod:`tdc_control.ros.follow_joint_trajectory`, its goals received by the loop as
  ``~/joint_trajectory`` messages are;
- ``~/reference`` (JointState) → reference knots, ``~/joint_trajectory`` (JointTrajectory) →
  :class:`~tdc_control.reference.trajectory.Trajectory` (checked and started by the loop as
  joint_trajectory_controller does, :mod:`tdc_control.reference.trajectory`);
- parameters: declared from the specs (an override naming none of them is refused at
  start-up); a SetParameters value of an unknown name, a wrong type or against its spec's
  rule is refused naming the field (:class:`~tdc_control.ros.params.CheckedParameters`);
  the on-set callback checks the whole new configuration (``ControlLoop.stage``, every
  parameter's rule by :func:`~tdc_control.loop.validation.validate_params`) and rejects it with
  the field, value and rule, or stages it; the parameters of one request are committed
  together for the next tick;
- ``ControlLoop.health()`` → ``/diagnostics`` at 1 Hz, and at once when the watchdog finds
  ``state_timeout`` exceeded, with ``lifecycle_state``.

A managed node: parameters are
declared at construction; configure checks them (``ControlLoop`` builds and validates the
whole set) and creates the loop, the publishers and the subscriptions; activate lets
commands flow (the loop resumes bumplessly, ``ControlLoop.activate``); deactivate publishes
one last command (``on_deactivate``: the last effort, or zero) and none after it, joint
states are ignored while inactive (``/diagnostics`` goes on); cleanup releases what
configure built. With ``autostart`` (the default) it configures and activates itself at
start-up: the unmanaged node it was.

Timing: ``joint_states`` is taken by a thread of its own
(:class:`~tdc_control.ros.input.DedicatedSubscription`), not by the executor, whose
per-wake-up overhead is most of a millisecond here; the executor serves parameters,
references and diagnostics. Everything that touches the loop holds one lock; nothing is
published under it but the tick's own messages.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from tdc_control import interface
from tdc_control.loop import urdf_limits
from tdc_control.loop.control_loop import ControlLoop, Outcome
from tdc_control.loop.envelope import JointMap, Sample
from tdc_control.loop.health import Health, Level
from tdc_control.loop.node_specs import CONTROLLER_NODE_SPECS, ON_DEACTIVATE
from tdc_control.loop.validation import controller_specs
from tdc_control.params import ConfigError, check_choice
from tdc_control.reference.stream import make_knot
from tdc_control.ros import jtc_interfaces, qos
from tdc_control.ros.controller_outputs import ControllerOutputs
from tdc_control.ros.diagnostics import diagnostic_array
from tdc_control.ros.events import NodeEventLog
from tdc_control.ros.follow_joint_trajectory import FollowJointTrajectoryServer
from tdc_control.ros.input import DedicatedSubscription
from tdc_control.ros.joint_state_samples import JointStateSamples
from tdc_control.ros.lifecycle import ManagedNode
from tdc_control.ros.params import check_types, node_params, parameters_to_dict, run_node
from tdc_control.ros.query_state import QueryStateService
from tdc_control.ros.realtime import CpuLatencyRequest, apply_process_settings
from tdc_control.ros.stamps import stamp_to_ns
from tdc_control.ros.trajectory_msg import from_msg

NODE_NAME = interface.CONTROLLER_NODE
COMMAND_TYPES = interface.COMMAND_TYPES

NODE_SPECS = CONTROLLER_NODE_SPECS


class ControllerNode(ManagedNode):
    """The ROS side of one :class:`~tdc_control.loop.control_loop.ControlLoop`; see the module
    docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._specs = {spec.name: spec for spec in controller_specs()}
        self._specs[urdf_limits.PARAM] = urdf_limits.ROBOT_DESCRIPTION_SPEC
        self.declare_managed(self._specs.values())
        # the URDF as ros2_control nodes take it: the parameter, else the last one published
        # (transient local) on robot_description; its joint limits, taken at configure
        self._urdf_topic = ''
        self._urdf_limits: list[urdf_limits.JointLimits] | None = None
        self.create_subscription(String, urdf_limits.PARAM, self._on_robot_description,
                                 qos.LATCHED)
        # The input thread and the executor's callbacks share the loop: one lock. Under it,
        # _active gates the tick path: nothing is answered or published while inactive.
        self._lock = threading.Lock()
        self._active = False
        self.loop: ControlLoop | None = None
        self._input: DedicatedSubscription | None = None
        # what configure created, each with its destroy method, for cleanup
        self._entities: list[tuple[Callable[[Any], Any], Any]] = []
        self._cpu_latency: CpuLatencyRequest | None = None
        self._goals: FollowJointTrajectoryServer | None = None
        self._commit = self.create_guard_condition(self._on_commit)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.start()

    # ------------------------------------------------------------------ lifecycle
    def _configure(self) -> None:
        params = node_params(self, self._specs)
        joints = tuple(params['joints'])
        if not joints or len(set(joints)) != len(joints):
            raise ConfigError(f'joints: {list(joints)!r} must be distinct joint names')
        urdf = params.pop(urdf_limits.PARAM) or self._urdf_topic
        self._urdf_limits = None
        if urdf:
            limits = urdf_limits.joint_limits(joints, urdf_limits.parse_limits(urdf))
            said, ranges = urdf_limits.constrain(params, joints, limits)
            self._urdf_limits = limits
            self.get_logger().info(urdf_limits.describe(joints, limits, said, ranges))
        self.joints, self.n = joints, len(joints)
        self.command_type = check_choice('command_type', params['command_type'], COMMAND_TYPES)
        loop = ControlLoop(params, self.n, log=NodeEventLog(self.get_logger()),
                           joint_names=self.joints)
        self._reference_map = JointMap(self.joints)
        self._out = ControllerOutputs(self, self.joints, self.command_type,
                                      int(params['state_publish_every']))
        # The tick path in raw CDR (tdc_control.ros.raw_cdr): joint_states decoded from the
        # serialized bytes straight into the joint order, the command written into one
        # preallocated message; no message object per tick.
        self._samples = JointStateSamples(self.joints)
        self._entities = [
            *self._out.entities(),
            (self.destroy_subscription,
             self.create_subscription(JointState, interface.REFERENCE, self._on_reference,
                                      qos.STREAM)),
            (self.destroy_subscription,
             self.create_subscription(JointTrajectory, interface.JOINT_TRAJECTORY,
                                      self._on_trajectory, qos.RELIABLE)),
            (self.destroy_timer, self.create_timer(1.0, self._publish_diagnostics))]
        with self._lock:
            self.loop = loop
        if self._out.jtc_state is not None:
            self._goals = FollowJointTrajectoryServer(
                self, self._lock, lambda: self.loop, lambda: self._active, params, self.joints)
            query = QueryStateService(self, self._lock, lambda: self.loop,
                                      lambda: self._active, self.joints)
            self._entities.append((self.destroy_service, query.service))
        else:
            self.get_logger().warning(f'no ~/follow_joint_trajectory and ~/controller_state '
                                      f'in the state layout: {jtc_interfaces.MISSING}')
        # Created here, closed at cleanup: its thread takes joint_states only while the
        # node is configured (and answers them only while active).
        self._input = DedicatedSubscription(self, JointState, interface.JOINT_STATES,
                                            self._on_joint_states, qos.SENSOR,
                                            int(params['thread_priority']),
                                            (self._watchdog_period(loop), self._watchdog),
                                            raw=True,
                                            busy_poll_s=float(params['realtime.busy_poll']))
        # every thread exists now
        self._cpu_latency = apply_process_settings(params, self.get_logger())
        config = loop.config
        self.get_logger().info(
            f'law {loop.law.name} on {", ".join(self.joints)}, L = '
            f'{loop.law.sample_period * 1e3:g} ms, reference {config.mode}, commands '
            f'{self.command_type}')

    def _activate(self) -> None:
        with self._lock:
            assert self.loop is not None
            self.loop.activate()
            self._active = True
        self.get_logger().info('active: commanding')

    def _deactivate(self) -> None:
        """No command after this one: ``on_deactivate`` hold (the last effort, if there was
        one) or zero, stamped with the last answered state; the drive's watchdog (e.g.
        tdc_plant_sim's ``on_command_timeout``) does the rest."""
        mode = check_choice('on_deactivate', self.get_parameter('on_deactivate').value,
                            ON_DEACTIVATE)
        with self._lock:
            self._active = False
            assert self.loop is not None
            if self._goals is not None:
                self._goals.deactivate()
            effort = self.loop.deactivate()
            if mode == 'zero':
                effort = np.zeros(self.n)
            if effort is not None:
                self._out.command(self.loop.supervisor.last_ns or 0, effort)
        said = 'no command yet' if effort is None else f'{mode} {effort.tolist()}'
        self.get_logger().info(f'inactive: last command {said}; joint_states ignored')

    def _release(self) -> None:
        """Undo :meth:`_configure` (cleanup, shutdown, error processing, the end)."""
        with self._lock:
            self._active = False
        if self._input is not None:     # its thread stopped and joined before the rest goes
            self._input.close()
            self._input = None
        if self._cpu_latency is not None:
            self._cpu_latency.close()
            self._cpu_latency = None
        if self._goals is not None:
            self._goals.destroy()
            self._goals = None
        for destroy, entity in self._entities:
            destroy(entity)
        self._entities = []
        with self._lock:
            self.loop = None

    def close(self) -> None:
        """Stop the input thread, withdraw the CPU latency request (before destroy_node)."""
        self._release()

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        try:
            check_types(self._specs, parameters)
            changes = parameters_to_dict(parameters)
            if self._urdf_limits is not None:
                urdf_limits.constrain(changes, self.joints, self._urdf_limits)
            with self._lock:
                # unconfigured: each value checked by its rule; the whole set at configure
                if self.loop is not None:
                    self.loop.stage(changes)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        # rclpy's SetParameters service calls this once per parameter of a request; the
        # guard condition fires once the request's callback is done, so the request's
        # parameters reach the law together, at one tick.
        self._commit.trigger()
        return SetParametersResult(successful=True)

    def _on_commit(self) -> None:
        state_every = int(self.get_parameter('state_publish_every').value)
        with self._lock:
            if self.loop is not None:
                self._out.state_every = state_every
                self.loop.commit()

    def _on_robot_description(self, msg: String) -> None:
        if msg.data != self._urdf_topic:
            self._urdf_topic = msg.data
            self.get_logger().info(f'{urdf_limits.PARAM} received ({len(msg.data)} bytes): its '
                                   'limits apply from the next configure')

    @staticmethod
    def _watchdog_period(loop: ControlLoop) -> float:
        # Fixed at configure (timers are not re-created from the input thread): a later,
        # shorter state_timeout is detected to within this period.
        return max(0.005, min(0.05, loop.config.state_timeout / 10.0))

    # ------------------------------------------------------------------ inputs
    def _on_joint_states(self, data: bytes) -> None:
        sample = self._samples.read(data)
        with self._lock:
            if not self._active or self.loop is None:    # an inactive node answers nothing
                return
            result = self.loop.tick(sample)
            if result.effort is None:
                return
            if result.outcome is Outcome.REPEAT:   # re-saturated: the limit may be lower now
                self._out.command(sample.stamp_ns, result.effort)
                return
            assert isinstance(sample, Sample)    # a command answers an accepted sample
            self._out.tick(sample, result.effort, self.loop)
            self.loop.record_tick()
            if self._goals is not None:
                self._goals.on_tick(sample, self.loop.reference.last)

    def _on_reference(self, msg: JointState) -> None:
        index, error = self._reference_map.lookup(msg.name)
        try:
            if index is None:
                raise ValueError(f'reference.name: {error}')
            velocity = np.asarray(msg.velocity)[index] if len(msg.velocity) else None
            if len(msg.position) != len(msg.name) or (
                    velocity is not None and len(msg.velocity) != len(msg.name)):
                raise ValueError('reference: array lengths do not match the names')
            knot = make_knot(stamp_to_ns(msg.header.stamp) * 1e-9, self.n,
                             np.asarray(msg.position)[index], velocity)
        except ValueError as exc:
            with self._lock:
                if self.loop is not None:
                    self.loop.count_reference('rejected')
            self.get_logger().warning(f'~/reference sample rejected: {exc}',
                                      throttle_duration_sec=1.0)
            return
        with self._lock:
            # kept while inactive too: topic mode interpolates knots around the activation
            if self.loop is not None:
                self.loop.add_reference(knot)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        trajectory = from_msg(msg)
        with self._lock:   # checked now (the last tick's stamp), started at the next tick
            if self._active and self.loop is not None:   # as JTC: ignored while inactive
                if self.loop.receive_trajectory(trajectory) is None and self._goals is not None:
                    self._goals.on_trajectory(trajectory)   # it replaces a goal's, as in JTC

    # ------------------------------------------------------------------ outputs
    def _watchdog(self) -> None:
        with self._lock:   # inactive: no samples are taken, so none are missed
            faulted = self._active and self.loop is not None and self.loop.check_timeout()
        if faulted:                 # off the tick path: report the fault at once
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        """Take the report under the lock; build and publish the message outside it, so
        the report holds the tick path for microseconds only."""
        with self._lock:
            if self.loop is None:
                return
            health = self.loop.health()
            active = self._active
        values = {**health.values, 'lifecycle_state': 'active' if active else 'inactive'}
        if active or health.level is Level.ERROR:
            health = Health(health.level, health.message, values)
        else:              # paused on purpose: not a warning (a fault still is an error)
            health = Health(Level.OK, 'inactive: no commands', values)
        self._out.diag_pub.publish(diagnostic_array(self, 'control loop', health,
                                                self.get_name()))


def main(args: Sequence[str] | None = None) -> int:
    return run_node(ControllerNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
