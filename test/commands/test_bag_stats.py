"""``tdc bag stats``: the run metrics of a bag equal those of the run it recorded; a bag with
only joint_states and effort_commands gives the effort metrics too."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tdc_control import cli
from tdc_control.bag.cdr import typestore
from tdc_control.bag.metadata import default_qos
from tdc_control.bag.writer import BagWriter
from tdc_control.commands.bag_stats import bag_metrics
from tdc_control.sim.bag_output import write_sim_bag
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import SimResult, simulate

CONFIG = Path(__file__).resolve().parents[2] / 'config'


@pytest.fixture(scope='module')
def chattering() -> SimResult:
    c, p = load_configs(str(CONFIG / 'tdcim_arm_2link.yaml'), str(CONFIG / 'arm_2link.yaml'),
                        ['m_bar=[0.15, 0.012]'])
    return simulate(c, p, 1.5)


def write_two_topics(result: SimResult, path: Path, resend_every: int = 0) -> None:
    """A bag of ``/joint_states`` and ``/effort_commands`` only (as a plain recorder of a
    ros2_control loop would have), each state optionally re-sent (a lockstep re-send)."""
    store = typestore('sensor_msgs/msg/JointState')
    types = store.types
    time_t, header_t = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    joint_t = types['sensor_msgs/msg/JointState']
    names, empty = list(result.joint_names), np.zeros(0)
    writer = BagWriter(path, 'none')
    try:
        for topic in ('/joint_states', '/effort_commands'):
            writer.add_topic(topic, 'sensor_msgs/msg/JointState', [default_qos()])
        for k in range(len(result.time_s)):
            t_ns = k * 1_000_000
            header = header_t(time_t(*divmod(t_ns, 1_000_000_000)), '')
            assert result.applied_effort is not None
            state = joint_t(header, names, result.position[k], empty, result.applied_effort[k])
            copies = 2 if resend_every and k % resend_every == 0 else 1
            for _ in range(copies):
                writer.write('/joint_states',
                             bytes(store.serialize_cdr(state, joint_t.__msgtype__)), t_ns)
            command = joint_t(header, names, empty, empty, result.effort[k])
            writer.write('/effort_commands',
                         bytes(store.serialize_cdr(command, joint_t.__msgtype__)), t_ns)
    finally:
        writer.close()


def test_bag_stats_equal_the_runs_metrics(chattering: SimResult, tmp_path: Path,
                                          capsys) -> None:
    bag = tmp_path / 'run'
    write_sim_bag(chattering, bag)
    recorded, direct = bag_metrics(str(bag)), chattering.metrics()
    assert recorded == direct
    assert recorded.chatter == [True, True] and recorded.saturated_fraction[0] > 0.2
    assert cli.main(['bag', 'stats', str(bag), '--json', '--settle', '0.5']) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['settle_s'] == 0.5 and summary['chatter'] == [True, True]
    assert cli.main(['bag', 'stats', str(bag)]) == 0
    text = capsys.readouterr().out
    assert 'joint1: CHATTER at' in text and 'SATURATED' in text


def test_a_bag_without_controller_state(chattering: SimResult, tmp_path: Path) -> None:
    bag = tmp_path / 'plain'
    write_two_topics(chattering, bag, resend_every=7)
    direct = chattering.metrics()
    plain = bag_metrics(str(bag))
    assert plain.effort_hf_rms == direct.effort_hf_rms and plain.chatter == direct.chatter
    assert plain.oscillation_hz == direct.oscillation_hz
    assert all(math.isnan(v) for v in plain.max_error_rad)        # no reference recorded
    assert all(math.isnan(v) for v in plain.saturated_fraction)   # no limit known ...
    limited = bag_metrics(str(bag), effort_limit=[100.0, 50.0])   # ... unless given
    assert limited.saturated_fraction == direct.saturated_fraction


def test_bag_stats_errors_name_the_bag(tmp_path: Path, capsys) -> None:
    assert cli.main(['bag', 'stats', str(tmp_path / 'nope')]) == 2
    assert 'nope' in capsys.readouterr().err


def test_plot_and_rerun_mark_the_chattering_joints(chattering: SimResult, tmp_path: Path,
                                                   capsys) -> None:
    bag = tmp_path / 'run'
    write_sim_bag(chattering, bag)
    assert cli.main(['plot', str(bag), '-o', str(tmp_path / 'run.png')]) == 0
    out = capsys.readouterr().out
    assert f'{bag}: joint1: CHATTER at' in out and 'SATURATED' in out
    assert (tmp_path / 'run.png').stat().st_size > 0
    assert cli.main(['rerun', str(bag), '--params-file', str(CONFIG / 'tdcim_arm_2link.yaml'),
                     '--set', 'm_bar=[0.15, 0.012]', '--json']) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['max_abs_difference'] == [0.0, 0.0]
    assert summary['metrics']['chatter'] == [True, True]
    assert summary['warnings'][0].startswith('joint1: CHATTER at')


def test_a_bag_written_through_serialize_message_reads_the_same(chattering: SimResult,
                                                                tmp_path: Path) -> None:
    """A bag a script wrote with rosbag2_py and rclpy's ``serialize_message`` (the usual
    recipe) holds slack bytes after each message that has an empty float64 sequence; rclpy
    and rosbag2 read it, and so must every analysis here."""
    from rclpy.serialization import deserialize_message, serialize_message

    from tdc_control.bag import BagReader, schema
    from tdc_control.bag.series import joint_series
    original, copied = tmp_path / 'run', tmp_path / 'serialize_message'
    write_sim_bag(chattering, original)
    reader = BagReader(original)
    writer = BagWriter(copied, 'none')
    grown = 0
    try:
        for name, topic in reader.topics.items():
            writer.add_topic(name, topic.type, topic.offered_qos_profiles)
        for message in reader.messages():
            cls = schema.message_class(message.type)
            data = serialize_message(deserialize_message(message.data, cls))
            grown += len(data) > len(message.data)
            writer.write(message.topic, data, message.log_time_ns)
    finally:
        writer.close()
    assert grown > 0                                   # the slack is there
    assert bag_metrics(str(copied)) == bag_metrics(str(original))
    for topic in ('/joint_states', '/effort_commands'):
        a, b = joint_series(BagReader(original), topic), joint_series(BagReader(copied), topic)
        np.testing.assert_array_equal(a.stamp_ns, b.stamp_ns)
        for field in ('position', 'velocity', 'effort'):
            x, y = getattr(a, field), getattr(b, field)
            assert (x is None) == (y is None)
            if x is not None:
                np.testing.assert_array_equal(x, y)


def test_stats_give_the_latency_the_plant_recorded(tmp_path: Path, capsys) -> None:
    """A run whose commands took effect 1.3 ms after their samples (a ``tdc sim --latency``
    bag, with the plant's records as the plant node publishes them): ``tdc bag stats``
    gives that latency, every command after the next sample; a bag without the records
    (lockstep: each at its sample) gives none."""
    from tdc_control.latency.model import LatencyModel
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    write_sim_bag(simulate(c, p, 0.5, latency=LatencyModel('constant', 0.0013)),
                  tmp_path / 'late')
    write_sim_bag(simulate(c, p, 0.5), tmp_path / 'lockstep')
    assert cli.main(['bag', 'stats', str(tmp_path / 'late'), '--json']) == 0
    latency = json.loads(capsys.readouterr().out)['latency']
    assert latency['mean_s'] == pytest.approx(0.0013, abs=1e-9)
    assert latency['p99_s'] == pytest.approx(0.0013, abs=1e-9)
    assert latency['late_fraction'] == 1.0 and latency['outages'] == 0
    assert 490 <= latency['commands'] <= 500
    assert cli.main(['bag', 'stats', str(tmp_path / 'late')]) == 0
    assert 'sample → applied [ms]    : mean 1.300, p50 1.300' in capsys.readouterr().out
    assert cli.main(['bag', 'stats', str(tmp_path / 'lockstep'), '--json']) == 0
    assert json.loads(capsys.readouterr().out)['latency'] is None
