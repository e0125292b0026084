"""The bag tools (``tdc plot``, ``tdc rerun``, ``tdc bag stats``) on both forms of the
controller's state: the repository's bags (the law's layout on ``~/controller_state``), a
``tdc sim --output`` bag (control_msgs' type on ``~/controller_state``, the layout on
``~/law_state``) and a bag with the control_msgs ``~/controller_state`` alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.control_msgs import requires_control_msgs

from tdc_control.bag import BagReader
from tdc_control.bag.series import (
    CONTROLLER_STATE,
    JTC_STATE_TYPE,
    LAW_STATE,
    controller_state_series,
    state_topic,
)
from tdc_control.bag.writer import BagWriter
from tdc_control.commands.bag_stats import bag_metrics
from tdc_control.commands.plot import load_trace
from tdc_control.commands.rerun import rerun_bag
from tdc_control.loop.state_layout import FIELDS
from tdc_control.sim.bag_output import write_sim_bag
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config'


@pytest.mark.parametrize('law', ['tdcim', 'ipid'])
def test_the_repositorys_bags_still_read_with_the_layout_on_controller_state(law: str) -> None:
    bag = str(REPO / 'bags' / law)
    reader = BagReader(bag)
    assert reader.topics[CONTROLLER_STATE].type == 'std_msgs/msg/Float64MultiArray'
    assert LAW_STATE not in reader.topics and state_topic(reader) == CONTROLLER_STATE
    joints, fields = controller_state_series(reader)
    assert joints == ('joint1',) and set(fields) == set(FIELDS)
    trace = load_trace(bag)
    assert np.array_equal(trace.reference, fields['reference'])
    metrics = bag_metrics(bag)
    assert np.isfinite(metrics.max_error_rad).all()        # the layout's error, by stamp
    assert np.isfinite(metrics.saturated_fraction).all()   # its effort_unsaturated
    params, _ = load_configs(str(CONFIG / f'{law}.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    rerun = rerun_bag(bag, params)
    assert rerun['matched'] > 1000 and rerun['max_abs_difference'][0] is not None


@pytest.fixture(scope='module')
def sim_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    controller, plant = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    bag = tmp_path_factory.mktemp('sim') / 'tdcim'
    write_sim_bag(simulate(controller, plant, 1.0), bag)
    return bag


def without(source: Path, topic: str, output: Path) -> Path:
    """A copy of ``source`` without ``topic`` (a bag that recorded the rest only)."""
    reader = BagReader(str(source))
    writer = BagWriter(output, 'none')
    try:
        for info in reader.metadata.topics:
            if info.name != topic:
                writer.add_topic(info.name, info.type, info.offered_qos_profiles)
        for message in reader.messages([t.name for t in reader.metadata.topics
                                        if t.name != topic]):
            writer.write(message.topic, message.data, message.log_time_ns)
    finally:
        writer.close()
    return output


@requires_control_msgs
def test_a_sim_bag_carries_control_msgs_state_and_the_law_state(sim_bag: Path) -> None:
    reader = BagReader(str(sim_bag))
    assert reader.topics[CONTROLLER_STATE].type == JTC_STATE_TYPE
    assert state_topic(reader) == LAW_STATE
    joints, law = controller_state_series(reader)
    assert set(law) == set(FIELDS)
    jtc_joints, jtc = controller_state_series(reader, CONTROLLER_STATE)
    assert jtc_joints == joints == ('joint1',)
    for name in ('stamp', 'reference', 'position', 'error', 'effort'):
        assert np.array_equal(jtc[name], law[name]), name
    assert 'velocity' in jtc and 'effort_unsaturated' not in jtc


@requires_control_msgs
def test_the_bag_tools_read_a_bag_with_control_msgs_state_alone(sim_bag: Path,
                                                                tmp_path: Path) -> None:
    alone = without(sim_bag, LAW_STATE, tmp_path / 'alone')
    reader = BagReader(str(alone))
    assert state_topic(reader) == CONTROLLER_STATE
    assert reader.topics[CONTROLLER_STATE].type == JTC_STATE_TYPE
    full, alone_s = str(sim_bag), str(alone)
    assert np.array_equal(load_trace(alone_s).effort, load_trace(full).effort)
    assert np.array_equal(load_trace(alone_s).position, load_trace(full).position)
    stats, reference = bag_metrics(alone_s), bag_metrics(full)
    assert np.array_equal(stats.max_error_rad, reference.max_error_rad)
    assert np.isfinite(stats.max_error_rad).all()
    params, _ = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    assert rerun_bag(alone_s, params)['max_abs_difference'] == rerun_bag(full, params)[
        'max_abs_difference']
