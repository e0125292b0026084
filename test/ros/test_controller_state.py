"""``~/controller_state`` as control_msgs' JointTrajectoryControllerState, written as CDR into
a preallocated buffer: the bytes decode to the message JTC would fill (no DDS). (Compared as
messages: rclpy's serialize_message leaves its padding bytes uninitialised.)"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest
from support.control_msgs import requires_control_msgs

from tdc_control.reference.generators import ReferenceSample

pytestmark = requires_control_msgs


def expected(joints: list[str], stamp_ns: int, reference: ReferenceSample,
             position: np.ndarray, velocity: np.ndarray | None, effort: np.ndarray) -> Any:
    """The message as JTC fills it."""
    from control_msgs.msg import JointTrajectoryControllerState
    msg = JointTrajectoryControllerState(joint_names=joints)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.reference.positions = reference.position.tolist()
    if reference.velocity is not None:
        msg.reference.velocities = reference.velocity.tolist()
    if reference.acceleration is not None:
        msg.reference.accelerations = reference.acceleration.tolist()
    msg.feedback.positions = position.tolist()
    msg.error.positions = (reference.position - position).tolist()
    if velocity is not None and reference.velocity is not None:
        msg.feedback.velocities = velocity.tolist()
        msg.error.velocities = (reference.velocity - velocity).tolist()
    msg.output.effort = effort.tolist()
    return msg


@pytest.mark.parametrize('n', [1, 6])
def test_the_buffer_decodes_to_the_message_of_each_tick(n: int) -> None:
    from rclpy.serialization import deserialize_message

    from tdc_control.ros.controller_state import ControllerStateMessage
    joints = [f'joint_{i}' for i in range(n)]
    state = ControllerStateMessage(joints)
    rng = np.random.default_rng(3)
    for k, (ref_vel, ref_acc, vel) in enumerate(itertools.product((True, False), repeat=3)):
        values = rng.normal(size=(5, n))
        reference = ReferenceSample(values[0], values[1] if ref_vel else None,
                                    values[2] if ref_acc else None)
        velocity = values[4] if vel else None
        stamp_ns = 1_700_000_000_123_456_789 + k
        data = state.fill(stamp_ns, reference, values[3], velocity, -values[3])
        assert deserialize_message(data, state.msg_type) == expected(
            joints, stamp_ns, reference, values[3], velocity, -values[3])
    # a later tick of a layout made before: still the right bytes
    reference = ReferenceSample(np.ones(n), np.zeros(n), np.zeros(n))
    data = state.fill(7, reference, np.zeros(n), np.ones(n), np.ones(n))
    assert deserialize_message(data, state.msg_type) == expected(
        joints, 7, reference, np.zeros(n), np.ones(n), np.ones(n))
