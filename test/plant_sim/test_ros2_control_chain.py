"""The ros2_control chain emulation without ROS: joint_state_broadcaster's message layout
and forward_command_controller's timing in real time."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.params import ConfigError
from tdc_plant_sim import build_plant
from tdc_plant_sim.ros2_control_chain import BroadcasterLayout, ForwardCommandDriver

L = 0.001


class _Recorder:
    """A plant stand-in that records the effort of each step."""

    def __init__(self, plant):
        self.plant = plant
        self.steps = []

    def __getattr__(self, name):
        return getattr(self.plant, name)

    def step(self, effort, duration):
        self.steps.append((float(np.asarray(effort)[0]), duration))
        self.plant.step(effort, duration)


def _driver():
    plant = _Recorder(build_plant({'model': 'arm_1dof', 'sample_period': L}))
    return plant, ForwardCommandDriver(plant, L, 0, 0.05, 10.0)


def test_broadcaster_order_and_missing_interfaces_are_nan():
    layout = BroadcasterLayout(('a', 'b', 'c'), {'ros2_control.joints': ['c', 'a', 'b'],
                                                 'ros2_control.without_effort': ['a'],
                                                 'ros2_control.without_velocity': ['b']})
    assert layout.names == ('c', 'a', 'b')
    position, velocity, effort = layout.arrays(np.array([1.0, 2.0, 3.0]),
                                               np.array([10.0, 20.0, 30.0]),
                                               np.array([0.1, 0.2, 0.3]))
    assert position.tolist() == [3.0, 1.0, 2.0]
    np.testing.assert_array_equal(velocity, [30.0, 10.0, np.nan])
    np.testing.assert_array_equal(effort, [0.3, np.nan, 0.2])
    assert np.isnan(layout.arrays(position, None, effort)[1]).all()   # no velocity measured


@pytest.mark.parametrize('params, field', [({'ros2_control.joints': ['a', 'x']}, 'joints'),
                                           ({'ros2_control.without_effort': ['x']}, 'effort')])
def test_broadcaster_refuses_joints_the_model_does_not_have(params, field):
    with pytest.raises(ConfigError, match=field):
        BroadcasterLayout(('a', 'b'), params)


def test_latest_command_wins_and_takes_effect_at_the_next_update():
    plant, driver = _driver()
    assert driver.tick(0.0).publish and driver.braked           # braked: no command yet
    driver.advance()
    assert plant.steps == []
    driver.command(np.array([1.0]), None, 0.0005)
    driver.tick(0.001)                   # update: the first command written, brake released
    assert not driver.braked
    driver.advance()
    driver.command(np.array([2.0]), None, 0.0012)
    driver.command(np.array([3.0]), None, 0.0015)                 # latest wins
    driver.tick(0.002)
    driver.advance()
    driver.tick(0.003)                   # no new command: the last one held a second period
    driver.advance()
    assert [effort for effort, _ in plant.steps] == [1.0, 3.0, 3.0]
    assert all(duration == L for _, duration in plant.steps)
    assert driver.held_updates == 1
    assert driver.reported_effort.tolist() == [3.0]
