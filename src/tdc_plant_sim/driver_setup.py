"""The driver a plant node's parameters ask for (:func:`build_driver`): lockstep or realtime
(a stock ros2_control chain's forward command controller in realtime), with its test-only
state faults and, in lockstep, its command latency. ROS-free."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from tdc_control.latency.delay_line import DelayLine
from tdc_control.latency.model import ROS2_CONTROL, LatencyModel
from tdc_control.loop.health import EventLog
from tdc_control.params import ConfigError
from tdc_plant_sim.drivers import DRIVERS, FAULT_SPECS, Driver, LockstepDriver, StateFaults
from tdc_plant_sim.plant import Plant
from tdc_plant_sim.ros2_control_chain import BroadcasterLayout, ForwardCommandDriver


def build_driver(plant: Plant, params: Mapping[str, Any], mode: str,
                 chain: BroadcasterLayout | None, period_s: float, total_steps: int,
                 log: EventLog) -> Driver:
    """The driver of ``plant`` in ``mode`` for ``total_steps`` periods (0: no end).

    ``latency`` (other than constant 0) is lockstep's only, and not with a ros2_control
    ``chain``, whose read → update → write has its own delay (one period); a ConfigError
    names the value and what was expected. Fault injection on joint_states (test only) is
    said as a WARNING, a latency as an INFO.
    """
    driver_class = (ForwardCommandDriver if chain is not None and mode == 'realtime'
                    else DRIVERS[mode])
    driver = driver_class(plant, period_s, total_steps, float(params['lockstep_timeout']),
                          float(params['command_timeout']), log,
                          str(params['on_command_timeout']))
    driver.faults = StateFaults.from_params(params)
    if driver.faults.active:
        log(logging.WARNING, 'TEST ONLY fault injection on joint_states: ' + ', '.join(
            f'{s.name} = {params[s.name]}' for s in FAULT_SPECS), None)
    latency = LatencyModel.parse(str(params['latency']), int(params['latency_seed']))
    if latency.distribution != 'constant' or latency.low_s > 0:
        if mode != 'lockstep':
            raise ConfigError(f'latency: {params["latency"]!r} is for lockstep mode; '
                              f'mode is {mode!r} (its transport has its own delay)')
        assert isinstance(driver, LockstepDriver)
        if chain is not None:
            raise ConfigError(f'latency: {params["latency"]!r}: interface '
                              'ros2_control has its own delay (one period); expected 0')
        driver.delay = DelayLine(latency, period_s, plant)
        log(logging.INFO, f'lockstep with latency {latency.describe()} s', None)
    if chain is not None and isinstance(driver, LockstepDriver):
        # read → update → write: the answer to state k takes effect at update k+1
        driver.delay = DelayLine(LatencyModel.parse(ROS2_CONTROL), period_s, plant)
    return driver
