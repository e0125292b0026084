"""What the plant node publishes: ``joint_states`` (raw CDR into one preallocated message;
one message each under the test-only state faults), ``/clock``, ``~/applied_commands`` and
``/diagnostics``."""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, TimeReference

from tdc_control import interface
from tdc_control.loop.health import Health
from tdc_control.ros import qos
from tdc_control.ros.diagnostics import diagnostic_array
from tdc_control.ros.raw_cdr.encode import JointStateEncoder, TimeReferenceEncoder, encode_clock
from tdc_control.ros.stamps import set_stamp
from tdc_plant_sim.drivers import Driver
from tdc_plant_sim.plant import Plant
from tdc_plant_sim.ros2_control_chain import BroadcasterLayout


class PlantOutputs:
    """The plant node's publishers on ``node`` and what it publishes on them.

    joint_states reliable like joint_state_broadcaster (matches both kinds of subscriber),
    deep (a stalled recorder catches up); SystemDefaultsQoS (reliable) with a ros2_control
    ``chain``. ``~/applied_commands`` (``applied``) says when each command took effect, where
    that is not its sample (a latency is in play): what a replay of a recorded run needs
    (:func:`tdc_control.latency.from_bag.bag_delays`).
    """

    def __init__(self, node: Node, joints: Sequence[str], chain: BroadcasterLayout | None,
                 publish_clock: bool, applied: bool) -> None:
        self._node = node
        self._joints = joints
        self._chain = chain
        self.state_pub = node.create_publisher(
            JointState, interface.JOINT_STATES,
            qos.STREAM if chain is None else qos.RELIABLE)   # SystemDefaultsQoS
        self.clock_pub = (node.create_publisher(Clock, interface.CLOCK, qos.STREAM)
                          if publish_clock else None)
        self._diag_pub = node.create_publisher(DiagnosticArray, interface.DIAGNOSTICS,
                                               qos.RELIABLE)
        self._applied_pub: Publisher | None = None
        if applied:
            self._applied_pub = node.create_publisher(
                TimeReference, interface.APPLIED_COMMANDS, qos.RECORDS)
            self._applied_encoder = TimeReferenceEncoder(interface.APPLIED_COMMANDS_SOURCE)
        # built at the first state: velocity where the model measures it, the same for
        # every state of a model (an extra measure() now would draw a noise sample)
        self._encoder: JointStateEncoder | None = None
        self._msg = JointState(name=list(joints))

    def state(self, plant: Plant, driver: Driver, resend: bool = False) -> None:
        """The model's state now, stamped with the driver's time (with ``/clock``, unless a
        re-send), then the commands that took effect in the period it closes."""
        measurement = plant.measure()
        stamp_ns = driver.state_ns
        faults = driver.faults
        names, position, velocity, effort = (self._joints, measurement.position,
                                             measurement.velocity, driver.reported_effort)
        if self._chain is not None:                # as joint_state_broadcaster sends them
            names = self._chain.names
            position, velocity, effort = self._chain.arrays(position, velocity, effort)
        if not faults.active:
            if self._encoder is None:
                self._encoder = JointStateEncoder(names, velocity is not None)
            self.state_pub.publish(self._encoder.encode(stamp_ns, position, velocity, effort))
        else:                                   # test only: each state its own message
            msg = self._msg
            msg.name = list(names)
            set_stamp(msg.header.stamp, stamp_ns)
            msg.position = position.tolist()
            msg.velocity = [] if velocity is None else velocity.tolist()
            msg.effort = effort.tolist()
            for state in faults.send(time.perf_counter(), copy.deepcopy(msg)):
                self.state_pub.publish(state)
        if self.clock_pub is not None and not resend:
            self.clock_pub.publish(encode_clock(stamp_ns))
        driver.sent(time.perf_counter(), resend)
        if self._applied_pub is not None and driver.applied:
            # after the state: it delays no answer
            for command_ns, at_ns in driver.applied:
                self._applied_pub.publish(self._applied_encoder.encode(at_ns, command_ns))
            driver.applied.clear()

    def release_delayed(self, driver: Driver) -> None:
        """Publish the (test-only) delayed states whose time has come."""
        faults = driver.faults
        if faults.active:
            for state in faults.due(time.perf_counter()):
                self.state_pub.publish(state)

    def health(self, health: Health, model: str) -> None:
        """One ``/diagnostics`` report of the plant ``model``."""
        self._diag_pub.publish(diagnostic_array(self._node, 'plant', health, model))
