"""The bag format without DDS: schema text, metadata.yaml v9, splitting, readers, recovery.

Every bag written here is also read by rosbags and mcap_ros2 (``check_third_party_readers``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml
from support.bags import check_third_party_readers

from tdc_control.bag import BagError, BagReader, BagWriter
from tdc_control.bag.cdr import deserialize, serialize, typestore
from tdc_control.bag.metadata import default_qos
from tdc_control.bag.recover import recover
from tdc_control.bag.schema import message_definition, type_hash

# The rosbag2 ros2msg text of sensor_msgs/msg/JointState, written by hand from the format
# description (rosbag2 docs/message_definition_encoding.md + LocalMessageDefinitionSource):
# the .msg file as installed, then each dependency depth-first, each after "\n", a line of 80
# '=' and "MSG: pkg/Type\n". The .msg texts are the Jazzy common_interfaces files.
JOINT_STATE_MSG = """\
# This is a message that holds data to describe the state of a set of torque controlled joints.
#
# The state of each joint (revolute or prismatic) is defined by:
#  * the position of the joint (rad or m),
#  * the velocity of the joint (rad/s or m/s) and
#  * the effort that is applied in the joint (Nm or N).
#
# Each joint is uniquely identified by its name
# The header specifies the time at which the joint states were recorded. All the joint states
# in one message have to be recorded at the same time.
#
# This message consists of a multiple arrays, one for each part of the joint state.
# The goal is to make each of the fields optional. When e.g. your joints have no
# effort associated with them, you can leave the effort array empty.
#
# All arrays in this message should have the same size, or be empty.
# This is the only way to uniquely associate the joint name with the correct
# states.

std_msgs/Header header

string[] name
float64[] position
float64[] velocity
float64[] effort
"""
HEADER_MSG = """\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
"""
TIME_MSG = """\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component.\x20
# e.g.
# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
"""  # \x20: the installed Time.msg has a trailing space there
LINE = '=' * 80
JOINT_STATE_SCHEMA = (JOINT_STATE_MSG + '\n' + LINE + '\nMSG: std_msgs/Header\n' + HEADER_MSG
                      + '\n' + LINE + '\nMSG: builtin_interfaces/Time\n' + TIME_MSG)


def test_joint_state_schema_is_byte_for_byte_rosbag2() -> None:
    assert message_definition('sensor_msgs/msg/JointState').encode() == (
        JOINT_STATE_SCHEMA.encode())


def test_dependencies_depth_first_sorted_once() -> None:
    text = message_definition('diagnostic_msgs/msg/DiagnosticArray')
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    # Sorted at each level (std::set), each descended into at once, each type once.
    assert headers == ['MSG: diagnostic_msgs/DiagnosticStatus', 'MSG: diagnostic_msgs/KeyValue',
                       'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    assert text.count(LINE) == 4


def test_type_hash_is_the_installed_rihs01() -> None:
    assert type_hash('sensor_msgs/msg/JointState') == (
        'RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e')
    with pytest.raises(ValueError, match='pkg/msg/Type'):
        type_hash('JointState')


def _joint_state(k: int) -> bytes:
    types = typestore('sensor_msgs/msg/JointState').types
    time_t, header_t = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    import numpy as np
    msg = types['sensor_msgs/msg/JointState'](
        header_t(time_t(k // 1000, (k % 1000) * 1_000_000), ''), ['joint1'],
        np.array([k * 1e-3]), np.array([], dtype=float), np.array([0.5 * k]))
    return serialize(msg)


def _write(directory: Path, count: int, **options: object) -> None:
    with BagWriter(directory, **options) as writer:  # type: ignore[arg-type]
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState',
                         [default_qos(), default_qos('best_effort')])
        for k in range(count):
            writer.write('/joint_states', _joint_state(k), 10**18 + k * 10**6,
                         10**18 + k * 10**6 - 500, k + 1)


def test_metadata_yaml_version_9_field_by_field(tmp_path: Path) -> None:
    bag = tmp_path / 'run'
    _write(bag, 3000, max_duration_s=1.0)
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())
    assert list(meta) == ['rosbag2_bagfile_information']
    info = meta['rosbag2_bagfile_information']
    assert set(info) == {'version', 'storage_identifier', 'duration', 'starting_time',
                         'message_count', 'topics_with_message_count', 'compression_format',
                         'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                         'ros_distro'}
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['duration'] == {'nanoseconds': 2999 * 10**6}
    assert info['starting_time'] == {'nanoseconds_since_epoch': 10**18}
    assert info['message_count'] == 3000
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['relative_file_paths'] == ['run_0.mcap', 'run_1.mcap', 'run_2.mcap']
    assert info['files'] == [
        {'path': f'run_{i}.mcap', 'starting_time': {'nanoseconds_since_epoch': 10**18 + i * 10**9},
         'duration': {'nanoseconds': 999 * 10**6}, 'message_count': 1000} for i in range(3)]
    assert info['custom_data'] == {}
    assert info['ros_distro'] == 'jazzy'
    (topic,) = info['topics_with_message_count']
    assert topic['message_count'] == 3000
    tm = topic['topic_metadata']
    assert set(tm) == {'name', 'type', 'serialization_format', 'offered_qos_profiles',
                       'type_description_hash'}
    assert (tm['name'], tm['type'], tm['serialization_format']) == (
        '/joint_states', 'sensor_msgs/msg/JointState', 'cdr')
    assert tm['type_description_hash'] == type_hash('sensor_msgs/msg/JointState')
    infinite = {'sec': 9223372036, 'nsec': 854775807}
    assert tm['offered_qos_profiles'] == [
        {'history': 'unknown', 'depth': 0, 'reliability': reliability,
         'durability': 'volatile', 'deadline': infinite, 'lifespan': infinite,
         'liveliness': 'automatic', 'liveliness_lease_duration': infinite,
         'avoid_ros_namespace_conventions': False} for reliability in ('reliable', 'best_effort')]
    assert check_third_party_readers(bag) == {'/joint_states': 3000}


def test_mcap_records_are_rosbag2s(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    bag = tmp_path / 'b'
    _write(bag, 10)
    with open(bag / 'b_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary is not None
        (schema,) = summary.schemas.values()
        assert (schema.name, schema.encoding) == ('sensor_msgs/msg/JointState', 'ros2msg')
        assert schema.data.decode() == JOINT_STATE_SCHEMA
        (channel,) = summary.channels.values()
        assert channel.message_encoding == 'cdr'
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        assert yaml.safe_load(channel.metadata['offered_qos_profiles'])[1]['reliability'] == (
            'best_effort')
        (record,) = list(reader.iter_metadata())
        assert record.name == 'rosbag2'
        stored = yaml.safe_load(record.metadata['serialized_metadata'])
        assert stored['version'] == 9 and stored['message_count'] == 10
        messages = [m for _, _, m in reader.iter_messages()]
    assert [m.log_time - m.publish_time for m in messages] == [500] * 10
    assert [m.data for m in messages] == [_joint_state(k) for k in range(10)]


def test_cdr_round_trip_and_rclpy_agree(tmp_path: Path) -> None:
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    data = _joint_state(1234)
    assert len(data) % 4 == 0 and data[:4] == b'\x00\x01\x00\x00'
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 234_000_000)
    assert list(msg.position) == [1.234] and list(msg.velocity) == [] and (
        list(msg.effort) == [617.0])
    assert deserialize(data, 'sensor_msgs/msg/JointState').effort.tolist() == [617.0]


def test_split_by_size_and_reader_order(tmp_path: Path) -> None:
    bag = tmp_path / 'split'
    _write(bag, 4000, max_size=30_000, compression='none')
    reader = BagReader(bag)
    assert len(reader.paths) >= 3
    assert all(p.stat().st_size < 60_000 for p in reader.paths)
    times = [m.log_time_ns for m in reader.messages()]
    assert times == sorted(times) and len(times) == 4000
    assert check_third_party_readers(bag) == {'/joint_states': 4000}


def test_never_overwrites(tmp_path: Path) -> None:
    bag = tmp_path / 'b'
    _write(bag, 5)
    before = (bag / 'b_0.mcap').read_bytes()
    with pytest.raises(BagError, match='never overwritten'):
        _write(bag, 5)
    assert (bag / 'b_0.mcap').read_bytes() == before


def test_recover_after_a_kill_keeps_everything_flushed(tmp_path: Path) -> None:
    bag = tmp_path / 'live'
    writer = BagWriter(bag, flush_interval_s=3600.0)
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    for k in range(2500):
        writer.write('/joint_states', _joint_state(k), 10**9 + k * 10**6)
        if k == 1999:
            writer.flush()
    # "SIGKILL": the file as it is on disk now (the flushed part plus a partial chunk).
    killed = tmp_path / 'killed'
    killed.mkdir()
    shutil.copy(bag / 'live_0.mcap', killed / 'killed_0.mcap')
    writer.close()
    with open(killed / 'killed_0.mcap', 'ab') as handle:
        handle.write(b'\x06' + b'\xff' * 40)      # a torn record after the last flush
    with pytest.raises(BagError):
        BagReader(killed)
    torn = (killed / 'killed_0.mcap').read_bytes()
    metadata, notes = recover(killed)
    assert metadata.message_count == 2000
    assert (killed / 'killed_0.mcap.orig').read_bytes() == torn     # the original, unchanged
    reader = BagReader(killed)
    assert [m.data for m in reader.messages()] == [_joint_state(k) for k in range(2000)]
    assert reader.topics['/joint_states'].offered_qos_profiles == [default_qos()]
    assert check_third_party_readers(killed) == {'/joint_states': 2000}
    # A complete bag is refused and left alone.
    before = {p.name: p.read_bytes() for p in killed.iterdir()}
    with pytest.raises(BagError, match='nothing to recover'):
        recover(killed)
    assert {p.name: p.read_bytes() for p in killed.iterdir()} == before


def test_topic_selection() -> None:
    from tdc_control.bag.recorder import Selection, TopicStats
    chosen = Selection(['/joint_states'], regex='/tdc_controller/.*', exclude='.*/debug')
    assert [t for t in ('/joint_states', '/tdc_controller/controller_state',
                        '/tdc_controller/debug', '/rosout') if chosen.selects(t)] == [
        '/joint_states', '/tdc_controller/controller_state']
    assert Selection(all=True, exclude='/rosout').selects('/x')
    assert not Selection(all=True, exclude='/rosout').selects('/rosout')
    with pytest.raises(ValueError, match='name topics'):
        Selection()
    with pytest.raises(ValueError, match='--regex'):
        Selection(regex='(')
    stats = TopicStats(publishers=1)
    for seq in (5, 6, 7, 9, 10, 13):
        stats.count(seq)
    assert (stats.received, stats.lost) == (6, 3)
    stats.count(2)                       # a second publisher's numbering: cannot tell
    assert stats.lost is None
