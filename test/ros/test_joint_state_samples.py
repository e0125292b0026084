"""joint_states bytes to the loop's samples (:class:`JointStateSamples`), no DDS: the
``joints`` order by name, a rejection with the decoder's reason under the message's stamp,
or under ``NO_STAMP`` where the bytes carry none."""

from __future__ import annotations

import math

import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from tdc_control.loop.envelope import Rejected, Sample
from tdc_control.ros.joint_state_samples import NO_STAMP, JointStateSamples


def message(names: list[str], position: list[float], sec: int = 3) -> bytes:
    msg = JointState(name=names, position=position, velocity=[0.5] * len(names),
                     effort=[1.5] * len(names))
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, 250
    return serialize_message(msg)


def test_a_message_is_a_sample_in_the_joints_order() -> None:
    sample = JointStateSamples(('b', 'a')).read(message(['a', 'b', 'extra'], [1.0, 2.0, 3.0]))
    assert isinstance(sample, Sample) and sample.stamp_ns == 3 * 10**9 + 250
    assert sample.position.tolist() == [2.0, 1.0]
    assert sample.velocity is not None and sample.velocity.tolist() == [0.5, 0.5]


def test_nan_passes_to_the_loop_which_rules_on_it() -> None:
    sample = JointStateSamples(('a',)).read(message(['a'], [math.nan]))
    assert isinstance(sample, Sample) and np.isnan(sample.position[0])


def test_a_missing_joint_is_rejected_under_the_message_stamp() -> None:
    rejected = JointStateSamples(('a', 'b')).read(message(['a'], [1.0], sec=7))
    assert rejected == Rejected(7 * 10**9 + 250, 'missing_joint')


def test_bytes_without_a_stamp_are_rejected_under_no_stamp() -> None:
    rejected = JointStateSamples(('a',)).read(b'\x00\x01')
    assert isinstance(rejected, Rejected) and rejected.stamp_ns == NO_STAMP
    assert rejected.reason == 'malformed'
