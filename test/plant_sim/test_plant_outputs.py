"""What the plant node publishes (:class:`PlantOutputs`), through a stand-in node (no DDS):
the state with ``/clock`` (none on a re-send), then the commands that took effect; the
ros2_control chain's joint order; each state its own message under the test-only faults."""

from __future__ import annotations

import time
from typing import Any, cast

import numpy as np
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, TimeReference
from support.drivers import L, arm
from support.fake_node import FakeNode

from tdc_control import interface
from tdc_plant_sim.drivers import LockstepDriver, StateFaults
from tdc_plant_sim.plant_outputs import PlantOutputs
from tdc_plant_sim.ros2_control_chain import BroadcasterLayout


def test_a_state_then_clock_then_the_applied_commands() -> None:
    node, plant = FakeNode(), arm()
    driver = LockstepDriver(plant, L, 0, 0.05, 0.1)
    out = PlantOutputs(cast(Any, node), plant.joint_names, None, True, True)
    driver.applied.append((0, 2_000_000))
    out.state(plant, driver)
    states = node.publishers[interface.JOINT_STATES].sent
    state = deserialize_message(states[0], JointState)
    assert list(state.name) == list(plant.joint_names)
    assert np.allclose(state.position, plant.measure().position)
    clock = deserialize_message(node.publishers[interface.CLOCK].sent[0], Clock)
    assert (clock.clock.sec, clock.clock.nanosec) == (0, 0)
    applied = deserialize_message(node.publishers[interface.APPLIED_COMMANDS].sent[0],
                                  TimeReference)
    assert applied.header.stamp.nanosec == 2_000_000 and applied.time_ref.nanosec == 0
    assert applied.source == interface.APPLIED_COMMANDS_SOURCE and driver.applied == []
    out.state(plant, driver, resend=True)
    assert len(states) == 2 and len(node.publishers[interface.CLOCK].sent) == 1


def test_without_clock_and_applied_commands_only_states_and_diagnostics() -> None:
    node, plant = FakeNode(), arm()
    PlantOutputs(cast(Any, node), plant.joint_names, None, False, False)
    assert sorted(node.publishers) == sorted([interface.JOINT_STATES, interface.DIAGNOSTICS])


def test_a_ros2_control_chain_state_is_in_the_broadcasters_order_with_nan() -> None:
    node, plant = FakeNode(), arm()
    joint, = plant.joint_names
    chain = BroadcasterLayout(plant.joint_names, {'ros2_control.without_effort': [joint]})
    out = PlantOutputs(cast(Any, node), plant.joint_names, chain, False, False)
    out.state(plant, LockstepDriver(plant, L, 0, 0.05, 0.1))
    state = deserialize_message(node.publishers[interface.JOINT_STATES].sent[0], JointState)
    assert list(state.name) == [joint] and np.isnan(state.effort).all()


def test_under_faults_each_state_is_its_own_message_and_delayed_ones_come_due() -> None:
    node, plant = FakeNode(), arm()
    driver = LockstepDriver(plant, L, 0, 0.05, 0.1)
    driver.faults = StateFaults(delay_s=0.5)
    out = PlantOutputs(cast(Any, node), plant.joint_names, None, False, False)
    states = node.publishers[interface.JOINT_STATES].sent
    out.state(plant, driver)
    out.state(plant, driver, resend=True)
    out.release_delayed(driver)
    assert states == [] and driver.faults.counts['delayed'] == 2       # not due yet
    time.sleep(0.6)
    out.release_delayed(driver)
    assert len(states) == 2 and all(isinstance(s, JointState) for s in states)
    assert states[0] is not states[1]
