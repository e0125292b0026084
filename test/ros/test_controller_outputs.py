"""What the controller publishes (:class:`ControllerOutputs`), through a stand-in node (no
DDS): a command per tick, ~/controller_state and ~/law_state every ``state_publish_every``
commands starting with the first, each publisher destroyed at cleanup."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from support.fake_node import FakeNode
from support.loop_params import make_loop, sample

from tdc_control import interface
from tdc_control.loop import state_layout
from tdc_control.ros.controller_outputs import ControllerOutputs


def outputs(node: FakeNode, state_every: int,
            command_type: str = interface.JOINT_STATE_COMMAND) -> ControllerOutputs:
    return ControllerOutputs(cast(Any, node), ('joint1',), command_type, state_every)


def test_states_go_out_every_state_publish_every_commands_from_the_first() -> None:
    node, (loop, _, _) = FakeNode(), make_loop()
    out = outputs(node, 3)
    for k in range(7):
        result = loop.tick(sample(k))
        assert result.effort is not None
        out.tick(sample(k), result.effort, loop)
    commands = node.publishers[interface.EFFORT_COMMANDS].sent
    law = node.publishers[interface.LAW_STATE].sent
    assert len(commands) == 7 and len(law) == 3                     # commands 1, 4, 7
    assert len(node.publishers[interface.CONTROLLER_STATE].sent) == 3
    last = deserialize_message(commands[-1], JointState)
    assert (last.header.stamp.sec, last.header.stamp.nanosec) == divmod(6 * 10**6, 10**9)
    assert list(last.name) == ['joint1'] and np.allclose(last.effort, result.effort)
    layout = state_layout.layout_for(('joint1',))
    values = deserialize_message(law[-1], Float64MultiArray).data
    assert len(values) == layout.n_fields * layout.n_joints


def test_a_float64_multi_array_command_carries_the_effort_only() -> None:
    node = FakeNode()
    outputs(node, 1, interface.FLOAT64_MULTI_ARRAY_COMMAND).command(5, np.array([2.5]))
    data, = node.publishers[interface.EFFORT_COMMANDS].sent
    assert list(deserialize_message(data, Float64MultiArray).data) == [2.5]


def test_commands_and_states_are_lifecycle_publishers_diagnostics_not() -> None:
    node = FakeNode()
    out = outputs(node, 1)
    assert node.lifecycle == {interface.EFFORT_COMMANDS, interface.CONTROLLER_STATE,
                              interface.LAW_STATE}
    for destroy, entity in out.entities():
        destroy(entity)
    assert sorted(p.topic for p in node.destroyed) == sorted(node.publishers)
    assert interface.DIAGNOSTICS in node.publishers
