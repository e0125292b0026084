"""The plant node's driver from its parameters (:func:`build_driver`), in-process: the class
for the mode and interface, the test-only faults said, a latency only in lockstep and not
through a ros2_control chain."""

from __future__ import annotations

import logging
from typing import Any

import pytest
from support.drivers import L, arm
from support.loop_params import Events

from tdc_control.params import ConfigError
from tdc_plant_sim.driver_setup import build_driver
from tdc_plant_sim.drivers import FAULT_SPECS, LockstepDriver, RealtimeDriver
from tdc_plant_sim.node_specs import PLANT_NODE_SPECS
from tdc_plant_sim.ros2_control_chain import (
    ROS2_CONTROL_SPECS,
    BroadcasterLayout,
    ForwardCommandDriver,
)


def node_params(**overrides: Any) -> dict[str, Any]:
    """The plant node's parameters at their defaults."""
    params = {s.name: s.default for s in PLANT_NODE_SPECS + FAULT_SPECS + ROS2_CONTROL_SPECS}
    return {**params, **overrides}


def chain(params: dict[str, Any]) -> BroadcasterLayout:
    return BroadcasterLayout(arm().joint_names, params)


@pytest.mark.parametrize('mode, with_chain, expected', [
    ('lockstep', False, LockstepDriver), ('realtime', False, RealtimeDriver),
    ('lockstep', True, LockstepDriver), ('realtime', True, ForwardCommandDriver)])
def test_the_driver_class_follows_mode_and_interface(mode: str, with_chain: bool,
                                                     expected: type) -> None:
    params = node_params(lockstep_timeout=0.25, command_timeout=0.5, on_command_timeout='hold')
    driver = build_driver(arm(), params, mode, chain(params) if with_chain else None, L, 7,
                          Events())
    assert type(driver) is expected and driver.total_steps == 7
    assert (driver.resend_timeout_s, driver.command_timeout_s) == (0.25, 0.5)
    assert driver.on_command_timeout == 'hold' and not driver.faults.active
    # a ros2_control chain in lockstep: its answer takes effect one update later
    assert (getattr(driver, 'delay', None) is not None) == (with_chain and mode == 'lockstep')


def test_fault_injection_is_said_as_test_only() -> None:
    events = Events()
    driver = build_driver(arm(), node_params(**{'faults.drop': 0.25}), 'lockstep', None, L, 0,
                          events)
    assert driver.faults.active and driver.faults.drop == 0.25
    warning, = events.texts(logging.WARNING)
    assert warning.startswith('TEST ONLY fault injection on joint_states: faults.drop = 0.25')


def test_a_lockstep_latency_delays_the_commands_and_is_said() -> None:
    events = Events()
    driver = build_driver(arm(), node_params(latency='0.002'), 'lockstep', None, L, 0, events)
    assert isinstance(driver, LockstepDriver) and driver.delay is not None
    assert events.texts(logging.INFO)[-1] == 'lockstep with latency 0.002 s'


@pytest.mark.parametrize('mode, with_chain, message', [
    ('realtime', False, "latency: '0.002' is for lockstep mode; mode is 'realtime'"),
    ('lockstep', True, "latency: '0.002': interface ros2_control has its own delay"),
])
def test_a_latency_where_the_transport_has_its_own_is_refused(mode: str, with_chain: bool,
                                                              message: str) -> None:
    params = node_params(latency='0.002')
    with pytest.raises(ConfigError, match=message.replace('(', r'\(')):
        build_driver(arm(), params, mode, chain(params) if with_chain else None, L, 0, Events())
