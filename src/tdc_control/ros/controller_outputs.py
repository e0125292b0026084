"""What ``tdc_controller`` publishes: the effort command, after it (every
``state_publish_every`` commands) ``~/controller_state`` and ``~/law_state``, and
``/diagnostics``.

``~/controller_state`` is control_msgs/JointTrajectoryControllerState as
joint_trajectory_controller publishes it where control_msgs is here
(:mod:`tdc_control.ros.controller_state`), else the law's state layout; ``~/law_state`` the
law's internals (:mod:`tdc_control.loop.state_layout`). The command and the state layout are
written in raw CDR (:mod:`tdc_control.ros.raw_cdr`) into preallocated messages: no message
object per tick.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tdc_control import interface
from tdc_control.loop import state_layout
from tdc_control.loop.control_loop import ControlLoop
from tdc_control.loop.envelope import Sample
from tdc_control.ros import jtc_interfaces, qos
from tdc_control.ros.controller_state import ControllerStateMessage
from tdc_control.ros.lifecycle import ManagedNode
from tdc_control.ros.raw_cdr.encode import EffortCommandEncoder, Float64MultiArrayEncoder


class ControllerOutputs:
    """The publishers a configure creates on ``node`` and its cleanup destroys
    (:meth:`entities`), and what the tick path publishes on them. Commands, controller and
    law state on lifecycle publishers (nothing goes out while inactive, even if a path
    forgot); ``/diagnostics`` on a plain one (it goes on while inactive)."""

    def __init__(self, node: ManagedNode, joints: Sequence[str], command_type: str,
                 state_every: int) -> None:
        command_msg = (JointState if command_type == interface.JOINT_STATE_COMMAND
                       else Float64MultiArray)
        self.command_pub = node.create_lifecycle_publisher(
            command_msg, interface.EFFORT_COMMANDS, qos.STREAM)
        self.encoder = EffortCommandEncoder(joints, command_type)
        self.jtc_state = (ControllerStateMessage(joints) if jtc_interfaces.available()
                          else None)
        self.state_pub = node.create_lifecycle_publisher(
            Float64MultiArray if self.jtc_state is None else self.jtc_state.msg_type,
            interface.CONTROLLER_STATE, qos.STREAM)
        self.law_pub = node.create_lifecycle_publisher(
            Float64MultiArray, interface.LAW_STATE, qos.STREAM)
        self.state_encoder = state_encoder(joints)
        self.state_every = state_every
        self.since_state = state_every - 1       # the first command's state goes out
        self.diag_pub = node.create_publisher(DiagnosticArray, interface.DIAGNOSTICS,
                                              qos.RELIABLE)
        self._node = node

    def entities(self) -> list[tuple[Callable[[Any], Any], Any]]:
        """The publishers, each with its destroy method."""
        node = self._node
        return [(node.destroy_lifecycle_publisher, self.command_pub),
                (node.destroy_lifecycle_publisher, self.state_pub),
                (node.destroy_lifecycle_publisher, self.law_pub),
                (node.destroy_publisher, self.diag_pub)]

    def command(self, stamp_ns: int, effort: np.ndarray) -> None:
        """One ``effort_commands`` message, answering the state stamped ``stamp_ns``."""
        self.command_pub.publish(self.encoder.encode(stamp_ns, effort))

    def tick(self, sample: Sample, effort: np.ndarray, loop: ControlLoop) -> None:
        """The command, then (every ``state_publish_every`` commands) this tick's
        ~/controller_state and the law's internals on ~/law_state."""
        stamp_ns = sample.stamp_ns
        self.command(stamp_ns, effort)
        self.since_state += 1
        if self.since_state < self.state_every:
            return
        self.since_state = 0
        law_state = self.state_encoder.encode(state_layout.pack(stamp_ns * 1e-9,
                                                                 loop.law.internals))
        self.law_pub.publish(law_state)
        if self.jtc_state is None:
            self.state_pub.publish(law_state)
        elif loop.reference.last is not None:
            self.state_pub.publish(self.jtc_state.fill(stamp_ns, loop.reference.last,
                                                       sample.position, sample.velocity,
                                                       effort))


def state_encoder(joints: Sequence[str]) -> Float64MultiArrayEncoder:
    """The ``~/controller_state`` bytes with their self-describing layout, written in place
    (raw CDR, as the command: no message object to fill and serialise per tick)."""
    layout = state_layout.layout_for(joints)
    return Float64MultiArrayEncoder(
        [(layout.field_label, layout.n_fields, layout.n_fields * layout.n_joints),
         (layout.joint_label, layout.n_joints, layout.n_joints)],
        layout.n_fields * layout.n_joints)
