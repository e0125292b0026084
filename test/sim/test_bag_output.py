"""An in-process run written as the bag a live lockstep run records (sim.bag_output): the same
topics and types, one message per tick stamped k·L, the run's values exactly, and a bag that
rosbags and mcap_ros2 read too."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.bags import check_third_party_readers

from tdc_control import interface
from tdc_control.bag.reader import BagReader
from tdc_control.bag.series import joint_series
from tdc_control.latency.model import LatencyModel
from tdc_control.sim.bag_output import TOPICS, write_sim_bag
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import SimResult, simulate

CONFIG = Path(__file__).resolve().parents[2] / 'config'
DURATION_S = 0.05


def paper_run(latency: LatencyModel | None = None) -> SimResult:
    controller, plant = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    return simulate(controller, plant, DURATION_S, latency=latency)


def test_the_bag_holds_each_tick_of_the_run_exactly(tmp_path: Path) -> None:
    result = paper_run()
    write_sim_bag(result, tmp_path / 'run')
    reader = BagReader(tmp_path / 'run')
    counts = reader.verify()
    ticks = len(result.time_s)
    assert set(counts) == set(TOPICS)
    for topic in (interface.JOINT_STATES_TOPIC, interface.EFFORT_COMMANDS_TOPIC,
                  interface.CLOCK_TOPIC, interface.CONTROLLER_STATE_TOPIC):
        assert counts[topic] == ticks, topic
    states = joint_series(reader, interface.JOINT_STATES_TOPIC)
    commands = joint_series(reader, interface.EFFORT_COMMANDS_TOPIC)
    period_ns = round(result.sample_period * 1e9)
    assert states.stamp_ns.tolist() == [k * period_ns for k in range(ticks)]
    assert states.joints == result.joint_names
    assert states.position is not None and commands.effort is not None
    np.testing.assert_array_equal(states.position, result.position)
    np.testing.assert_array_equal(commands.effort, result.effort)
    assert result.applied_effort is not None and states.effort is not None
    np.testing.assert_array_equal(states.effort, result.applied_effort)
    assert check_third_party_readers(tmp_path / 'run') == counts


def test_a_run_with_a_latency_records_when_each_command_took_effect(tmp_path: Path) -> None:
    result = paper_run(LatencyModel('constant', 0.0004))
    write_sim_bag(result, tmp_path / 'late')
    counts = BagReader(tmp_path / 'late').verify()
    assert result.command_applied_s is not None
    # a record goes out with the state that closes the period the command took effect in:
    # the last command, taking effect after the last state, has none
    closed = result.command_applied_s <= result.time_s[-1]
    assert counts[interface.APPLIED_COMMANDS_TOPIC] == int(closed.sum()) == len(closed) - 1


def test_a_run_without_applied_effort_is_refused_by_name(tmp_path: Path) -> None:
    result = paper_run()
    result.applied_effort = None
    with pytest.raises(ValueError, match='applied_effort'):
        write_sim_bag(result, tmp_path / 'none')
    assert not (tmp_path / 'none').exists()
