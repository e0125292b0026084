"""Bags written the way each rosbag2 version wrote them, from the formats in rosbag2's sources
(``rosbag2_storage/yaml.hpp``, ``qos.cpp``, the sqlite3 and MCAP storage plugins).

Every bag holds the same loop, taken from a short ``tdc sim`` run and renamed as another
project would name it: ``/one_shot/joint_state`` (sensor_msgs/JointState),
``/one_shot/effort_commands`` (JointState, or std_msgs/Float64MultiArray as ros2_control's
JointGroupEffortController takes them) and ``/clock``. What differs is how it is stored:

=====================  =====================================================================
``v3_sqlite3``         Eloquent: version 3, no QoS, ``relative_file_paths`` prefixed with the
                       bag's name (relative to its parent), Foxy's sqlite3 tables
``v4_sqlite3``         Foxy: version 4, QoS a YAML string with integer enums and Fast DDS's old
                       infinite durations (2147483647 s, 4294967295 ns)
``v5_sqlite3_split``   Galactic/Humble: version 5, ``files``, split in two, ``schema`` table
``v6_mcap``            Humble + MCAP: version 6, ``custom_data``, channel QoS as integers
``v8_mcap_split``      Iron: version 8, ``type_description_hash``, ``ros_distro``, three files,
                       Float64MultiArray commands
``v9_mcap``            Jazzy: version 9, QoS as a list of maps with string enums
``v9_reindexed``       ``ros2 bag reindex`` (Jazzy): ``files: []``
``v5_db3_file_zstd``   Humble, compression mode FILE on sqlite3: ``NAME_0.db3.zstd``
``v9_file_zstd``       compression mode FILE: ``NAME_0.mcap.zstd``
``v9_message_zstd``    compression mode MESSAGE: every message's bytes one zstd frame
``single_mcap``        a single ``.mcap`` file (no metadata.yaml), Humble-style channels
``single_db3``         a single ``.db3`` file
=====================  =====================================================================
"""

from __future__ import annotations

import sqlite3
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zstandard
from mcap.writer import CompressionType, Writer

from tdc_control.bag import BagReader, schema
from tdc_control.bag.cdr import serialize, typestore
from tdc_control.bag.metadata import default_qos

STATES, COMMANDS, CLOCK = '/one_shot/joint_state', '/one_shot/effort_commands', '/clock'
JOINT_STATE, ARRAY = 'sensor_msgs/msg/JointState', 'std_msgs/msg/Float64MultiArray'
CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'
RENAME = {'/joint_states': STATES, '/effort_commands': COMMANDS, '/clock': CLOCK}
# QoS as Foxy..Iron stored it: integer enums (keep_last 1, reliable 1, volatile 2, automatic
# 1) and, from Foxy's Fast DDS, its "infinite" durations.
FOXY_INFINITE = {'sec': 2147483647, 'nsec': 4294967295}
QOS_INT = yaml.safe_dump([{
    'history': 3, 'depth': 0, 'reliability': 1, 'durability': 2,
    'deadline': FOXY_INFINITE, 'lifespan': FOXY_INFINITE, 'liveliness': 1,
    'liveliness_lease_duration': FOXY_INFINITE, 'avoid_ros_namespace_conventions': False}],
    sort_keys=False)
QOS_V9 = [default_qos()]


@dataclass(frozen=True)
class Msg:
    topic: str
    type: str
    data: bytes
    log_time_ns: int


def loop_messages(sim_bag: Path, array_commands: bool = False) -> list[Msg]:
    """The sim bag's loop topics, renamed (commands as Float64MultiArray if asked)."""
    reader = BagReader(sim_bag)
    out = []
    store = typestore(ARRAY)
    for message in reader.messages(list(RENAME)):
        topic, type_name, data = RENAME[message.topic], message.type, message.data
        if array_commands and topic == COMMANDS:
            from tdc_control.bag.cdr import deserialize
            effort = np.asarray(deserialize(data, JOINT_STATE).effort, dtype=float)
            cls = store.types[ARRAY]
            layout = store.types['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
            data, type_name = serialize(cls(layout=layout, data=effort)), ARRAY
        out.append(Msg(topic, type_name, data, message.log_time_ns))
    return out


def _types(messages: list[Msg]) -> dict[str, str]:
    return {m.topic: m.type for m in messages}


def _split(messages: list[Msg], parts: int) -> list[list[Msg]]:
    size = -(-len(messages) // parts)
    return [messages[i:i + size] for i in range(0, len(messages), size)]


# ------------------------------------------------------------------------------ storage
def write_db3(path: Path, messages: list[Msg], humble: bool = False, qos: bool = True) -> None:
    """A rosbag2_storage_default_plugins (Foxy) / rosbag2_storage_sqlite3 (Humble) file."""
    db = sqlite3.connect(path)
    qos_column = ', offered_qos_profiles TEXT NOT NULL' if qos else ''
    db.execute('CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT '
               f'NULL, serialization_format TEXT NOT NULL{qos_column})')
    db.execute('CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, '
               'timestamp INTEGER NOT NULL, data BLOB NOT NULL)')
    db.execute('CREATE INDEX timestamp_idx ON messages (timestamp ASC)')
    if humble:
        db.execute('CREATE TABLE schema(schema_version INTEGER PRIMARY KEY, ros_distro TEXT '
                   'NOT NULL)')
        db.execute("INSERT INTO schema VALUES (3, 'humble')")
        db.execute('CREATE TABLE metadata(id INTEGER PRIMARY KEY, metadata_version INTEGER '
                   'NOT NULL, metadata TEXT NOT NULL)')
    ids = {}
    for i, (topic, type_name) in enumerate(_types(messages).items(), start=1):
        ids[topic] = i
        values = (i, topic, type_name, 'cdr') + ((QOS_INT,) if qos else ())
        db.execute(f'INSERT INTO topics VALUES ({",".join("?" * len(values))})', values)
    db.executemany('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                   [(ids[m.topic], m.log_time_ns, m.data) for m in messages])
    db.commit()
    db.close()


def write_mcap(path: Path, messages: list[Msg], qos: str | list[dict[str, Any]],
               type_hash: bool = True, compress_messages: bool = False,
               chunk_size: int = 1024 * 1024) -> None:
    """A rosbag2_storage_mcap file: profile ros2, ros2msg schemas, channel metadata."""
    qos_text = qos if isinstance(qos, str) else yaml.safe_dump(qos, sort_keys=False)
    compressor = zstandard.ZstdCompressor()
    with open(path, 'wb') as stream:
        writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='rosbag2 (test reconstruction)')
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for topic, type_name in _types(messages).items():
            if type_name not in schemas:
                schemas[type_name] = writer.register_schema(
                    type_name, 'ros2msg', schema.message_definition(type_name).encode())
            meta = {'offered_qos_profiles': qos_text}
            if type_hash:
                meta['topic_type_hash'] = schema.type_hash(type_name)
            channels[topic] = writer.register_channel(topic, 'cdr', schemas[type_name], meta)
        for k, m in enumerate(messages):
            data = compressor.compress(m.data) if compress_messages else m.data
            writer.add_message(channels[m.topic], m.log_time_ns, data, m.log_time_ns, k)
        writer.finish()


# ------------------------------------------------------------------------------ metadata
def metadata(version: int, storage: str, files: list[tuple[str, list[Msg]]],
             messages: list[Msg], *, paths: list[str] | None = None, qos: Any = QOS_INT,
             compression: tuple[str, str] = ('', ''), files_field: bool = True) -> str:
    """metadata.yaml of ``version`` with the fields that version has (yaml.hpp)."""
    start = min(m.log_time_ns for m in messages)
    end = max(m.log_time_ns for m in messages)
    topics = []
    for topic, type_name in _types(messages).items():
        meta: dict[str, Any] = {'name': topic, 'type': type_name, 'serialization_format': 'cdr'}
        if version >= 4:
            meta['offered_qos_profiles'] = qos
        if version >= 7:
            meta['type_description_hash'] = schema.type_hash(type_name)
        topics.append({'topic_metadata': meta,
                       'message_count': sum(m.topic == topic for m in messages)})
    info: dict[str, Any] = {
        'version': version, 'storage_identifier': storage,
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': len(messages), 'topics_with_message_count': topics}
    if version >= 3:
        info['compression_format'], info['compression_mode'] = compression
    info['relative_file_paths'] = paths or [name for name, _ in files]
    if version >= 5:
        info['files'] = [] if not files_field else [
            {'path': name,
             'starting_time': {'nanoseconds_since_epoch': min(m.log_time_ns for m in part)},
             'duration': {'nanoseconds': max(m.log_time_ns for m in part)
                          - min(m.log_time_ns for m in part)},
             'message_count': len(part)} for name, part in files]
    if version >= 6:
        info['custom_data'] = {}
    if version >= 8:
        info['ros_distro'] = {8: 'iron', 9: 'jazzy'}[version]
    return yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False)


# ------------------------------------------------------------------------------ the bags
def _directory(root: Path, name: str) -> Path:
    bag = root / name
    bag.mkdir()
    return bag


def v3_sqlite3(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v3_sqlite3')
    write_db3(bag / 'v3_sqlite3_0.db3', msgs, qos=False)
    (bag / 'metadata.yaml').write_text(metadata(
        3, 'sqlite3', [('v3_sqlite3_0.db3', msgs)], msgs, paths=['v3_sqlite3/v3_sqlite3_0.db3']))
    return bag


def v4_sqlite3(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v4_sqlite3')
    write_db3(bag / 'v4_sqlite3_0.db3', msgs)
    (bag / 'metadata.yaml').write_text(metadata(4, 'sqlite3', [('v4_sqlite3_0.db3', msgs)],
                                                msgs))
    return bag


def v5_sqlite3_split(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v5_sqlite3_split')
    files = [(f'v5_sqlite3_split_{i}.db3', part) for i, part in enumerate(_split(msgs, 2))]
    for name, part in files:
        write_db3(bag / name, part, humble=True)
    (bag / 'metadata.yaml').write_text(metadata(5, 'sqlite3', files, msgs))
    return bag


def v6_mcap(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v6_mcap')
    write_mcap(bag / 'v6_mcap_0.mcap', msgs, QOS_INT, type_hash=False)
    (bag / 'metadata.yaml').write_text(metadata(6, 'mcap', [('v6_mcap_0.mcap', msgs)], msgs))
    return bag


def v8_mcap_split(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v8_mcap_split')
    files = [(f'v8_mcap_split_{i}.mcap', part) for i, part in enumerate(_split(msgs, 3))]
    for name, part in files:
        write_mcap(bag / name, part, QOS_INT, chunk_size=16 * 1024)
    (bag / 'metadata.yaml').write_text(metadata(8, 'mcap', files, msgs))
    return bag


def v9_mcap(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v9_mcap')
    write_mcap(bag / 'v9_mcap_0.mcap', msgs, QOS_V9)
    (bag / 'metadata.yaml').write_text(metadata(9, 'mcap', [('v9_mcap_0.mcap', msgs)], msgs,
                                                qos=QOS_V9))
    return bag


def v9_reindexed(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v9_reindexed')
    files = [(f'v9_reindexed_{i}.mcap', part) for i, part in enumerate(_split(msgs, 2))]
    for name, part in files:
        write_mcap(bag / name, part, QOS_V9)
    (bag / 'metadata.yaml').write_text(metadata(9, 'mcap', files, msgs, qos=QOS_V9,
                                                files_field=False))
    return bag


def v9_file_zstd(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v9_file_zstd')
    plain = bag / 'v9_file_zstd_0.mcap'
    write_mcap(plain, msgs, QOS_V9)
    packed = plain.with_name(plain.name + '.zstd')
    packed.write_bytes(zstandard.ZstdCompressor().compress(plain.read_bytes()))
    plain.unlink()
    (bag / 'metadata.yaml').write_text(metadata(9, 'mcap', [(packed.name, msgs)], msgs,
                                                qos=QOS_V9, compression=('zstd', 'FILE')))
    return bag


def v5_db3_file_zstd(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v5_db3_file_zstd')
    plain = bag / 'v5_db3_file_zstd_0.db3'
    write_db3(plain, msgs, humble=True)
    packed = plain.with_name(plain.name + '.zstd')
    packed.write_bytes(zstandard.ZstdCompressor().compress(plain.read_bytes()))
    plain.unlink()
    (bag / 'metadata.yaml').write_text(metadata(5, 'sqlite3', [(packed.name, msgs)], msgs,
                                                compression=('zstd', 'FILE')))
    return bag


def v9_message_zstd(root: Path, msgs: list[Msg]) -> Path:
    bag = _directory(root, 'v9_message_zstd')
    write_mcap(bag / 'v9_message_zstd_0.mcap', msgs, QOS_V9, compress_messages=True)
    (bag / 'metadata.yaml').write_text(metadata(
        9, 'mcap', [('v9_message_zstd_0.mcap', msgs)], msgs, qos=QOS_V9,
        compression=('zstd', 'MESSAGE')))
    return bag


def single_mcap(root: Path, msgs: list[Msg]) -> Path:
    path = root / 'single.mcap'
    write_mcap(path, msgs, QOS_INT, type_hash=False)
    return path


def single_db3(root: Path, msgs: list[Msg]) -> Path:
    path = root / 'single.db3'
    write_db3(path, msgs, humble=True)
    return path


FORMATS: dict[str, tuple[Callable[[Path, list[Msg]], Path], bool]] = {
    # name: (builder, commands as Float64MultiArray)
    'v3_sqlite3': (v3_sqlite3, False), 'v4_sqlite3': (v4_sqlite3, False),
    'v5_sqlite3_split': (v5_sqlite3_split, False), 'v6_mcap': (v6_mcap, False),
    'v8_mcap_split': (v8_mcap_split, True), 'v9_mcap': (v9_mcap, False),
    'v9_reindexed': (v9_reindexed, False), 'v5_db3_file_zstd': (v5_db3_file_zstd, False),
    'v9_file_zstd': (v9_file_zstd, False),
    'v9_message_zstd': (v9_message_zstd, False), 'single_mcap': (single_mcap, False),
    'single_db3': (single_db3, True),
}


def build(name: str, root: Path, sim_bag: Path) -> tuple[Path, list[Msg]]:
    builder, arrays = FORMATS[name]
    msgs = loop_messages(sim_bag, arrays)
    return builder(root, msgs), msgs


def by_topic(messages: list[Msg]) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = defaultdict(list)
    for m in messages:
        out[m.topic].append(m.data)
    return dict(out)


def read_bag(bag: Path) -> dict[str, list[bytes]]:
    """Every message's bytes per topic, as our reader reads them."""
    out: dict[str, list[bytes]] = defaultdict(list)
    for m in BagReader(bag).messages():
        out[m.topic].append(m.data)
    return dict(out)
