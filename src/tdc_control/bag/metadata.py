"""rosbag2 Jazzy ``metadata.yaml`` (format version 9): build, write atomically, read and check.

The layout (``rosbag2_storage/metadata_io.cpp``, version 9)::

    rosbag2_bagfile_information:
      version: 9
      storage_identifier: mcap
      duration: {nanoseconds: N}
      starting_time: {nanoseconds_since_epoch: N}
      message_count: N
      topics_with_message_count:
        - topic_metadata:
            name, type, serialization_format,
            offered_qos_profiles: [ {history, depth, reliability, durability,
                                     deadline: {sec, nsec}, lifespan: {sec, nsec}, liveliness,
                                     liveliness_lease_duration: {sec, nsec},
                                     avoid_ros_namespace_conventions}, ... ]
            type_description_hash: RIHS01_...
          message_count: N
      compression_format: ''        # chunk compression lives inside the MCAP file
      compression_mode: ''
      relative_file_paths: [NAME_0.mcap, ...]
      files: [ {path, starting_time: {nanoseconds_since_epoch}, duration: {nanoseconds},
                message_count}, ... ]
      custom_data: {}
      ros_distro: jazzy

Version 9 stores the QoS policies as strings (``keep_last``, ``reliable``, ...) and the list
as YAML, where version 8 had integers inside a YAML string.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

VERSION = 9
STORAGE = 'mcap'
ROS_DISTRO = 'jazzy'
METADATA_FILE = 'metadata.yaml'
ROOT_KEY = 'rosbag2_bagfile_information'
INFINITE_SEC, INFINITE_NSEC = 9223372036, 854775807     # RMW_DURATION_INFINITE
QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_topic', 'unknown', 'best_available')


class BagError(ValueError):
    """A bag (or its metadata) is missing, damaged or inconsistent; the text says where."""


def infinite() -> dict[str, int]:
    return {'sec': INFINITE_SEC, 'nsec': INFINITE_NSEC}


def default_qos(reliability: str = 'reliable', durability: str = 'volatile',
                history: str = 'unknown', depth: int = 0) -> dict[str, Any]:
    """An offered profile as the middleware reports it for a publisher (history unknown)."""
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': infinite(), 'lifespan': infinite(),
            'liveliness': 'automatic', 'liveliness_lease_duration': infinite(),
            'avoid_ros_namespace_conventions': False}


@dataclass
class TopicInfo:
    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]]
    type_description_hash: str
    message_count: int = 0
    serialization_format: str = 'cdr'


@dataclass
class FileInfo:
    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass
class BagMetadata:
    topics: list[TopicInfo]
    files: list[FileInfo]
    starting_time_ns: int = 0
    duration_ns: int = 0
    ros_distro: str = ROS_DISTRO
    custom_data: dict[str, str] = field(default_factory=dict)
    version: int = VERSION

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics)

    def to_dict(self) -> dict[str, Any]:
        """The mapping under ``rosbag2_bagfile_information`` (also the MCAP ``rosbag2``
        metadata record's ``serialized_metadata``)."""
        return {
            'version': self.version,
            'storage_identifier': STORAGE,
            'duration': {'nanoseconds': self.duration_ns},
            'starting_time': {'nanoseconds_since_epoch': self.starting_time_ns},
            'message_count': self.message_count,
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': t.name, 'type': t.type,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': [dict(q) for q in t.offered_qos_profiles],
                    'type_description_hash': t.type_description_hash},
                 'message_count': t.message_count} for t in self.topics],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [f.path for f in self.files],
            'files': [{'path': f.path,
                       'starting_time': {'nanoseconds_since_epoch': f.starting_time_ns},
                       'duration': {'nanoseconds': f.duration_ns},
                       'message_count': f.message_count} for f in self.files],
            'custom_data': dict(self.custom_data),
            'ros_distro': self.ros_distro,
        }


def dump(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)


def qos_yaml(profiles: list[dict[str, Any]]) -> str:
    """The MCAP channel's ``offered_qos_profiles`` string: the version-9 list as YAML."""
    return dump([dict(q) for q in profiles]) if profiles else ''


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a synced temp file and a rename: a reader sees the old
    file or the new one, never half of one."""
    tmp = path.with_name(f'.{path.name}.tmp')
    with open(tmp, 'w', encoding='utf-8') as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_metadata(directory: Path, metadata: BagMetadata) -> Path:
    path = Path(directory) / METADATA_FILE
    write_atomic(path, dump({ROOT_KEY: metadata.to_dict()}))
    return path


# ------------------------------------------------------------------------------ reading
def _get(mapping: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(mapping, Mapping) or key not in mapping:
        raise BagError(f'{where}: missing field {key!r}')
    value = mapping[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise BagError(f'{where}.{key}: {value!r} is not a {getattr(kind, "__name__", kind)}')
    return value


def _nanoseconds(mapping: Any, key: str, inner: str, where: str) -> int:
    value = _get(_get(mapping, key, Mapping, where), inner, int, f'{where}.{key}')
    if value < 0:
        raise BagError(f'{where}.{key}.{inner}: {value} is negative')
    return int(value)


def check_qos(profile: Any, where: str) -> dict[str, Any]:
    """One version-9 QoS map, every field present with a valid value."""
    if not isinstance(profile, Mapping):
        raise BagError(f'{where}: {profile!r} is not a QoS map')
    for key, choices in (('history', HISTORY), ('reliability', RELIABILITY),
                         ('durability', DURABILITY), ('liveliness', LIVELINESS)):
        value = _get(profile, key, str, where)
        if value not in choices:
            raise BagError(f'{where}.{key}: {value!r} is not one of {", ".join(choices)}')
    _get(profile, 'depth', int, where)
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        duration = _get(profile, key, Mapping, where)
        _get(duration, 'sec', int, f'{where}.{key}')
        _get(duration, 'nsec', int, f'{where}.{key}')
    _get(profile, 'avoid_ros_namespace_conventions', bool, where)
    return {key: profile[key] for key in QOS_KEYS}


def parse_metadata(data: Any, where: str) -> BagMetadata:
    info = _get(data, ROOT_KEY, Mapping, where)
    where = f'{where}: {ROOT_KEY}'
    version = _get(info, 'version', int, where)
    if version != VERSION:
        raise BagError(f'{where}.version: {version}; this reader handles rosbag2 version '
                       f'{VERSION} (Jazzy)')
    storage = _get(info, 'storage_identifier', str, where)
    if storage != STORAGE:
        raise BagError(f'{where}.storage_identifier: {storage!r}; only {STORAGE!r} is read')
    topics = []
    for i, entry in enumerate(_get(info, 'topics_with_message_count', list, where)):
        at = f'{where}.topics_with_message_count[{i}]'
        meta = _get(entry, 'topic_metadata', Mapping, at)
        tat = f'{at}.topic_metadata'
        profiles = _get(meta, 'offered_qos_profiles', list, tat)
        topics.append(TopicInfo(
            _get(meta, 'name', str, tat), _get(meta, 'type', str, tat),
            [check_qos(q, f'{tat}.offered_qos_profiles[{j}]') for j, q in enumerate(profiles)],
            _get(meta, 'type_description_hash', str, tat),
            _get(entry, 'message_count', int, at),
            _get(meta, 'serialization_format', str, tat)))
    files = []
    for i, entry in enumerate(_get(info, 'files', list, where)):
        at = f'{where}.files[{i}]'
        files.append(FileInfo(_get(entry, 'path', str, at),
                              _nanoseconds(entry, 'starting_time', 'nanoseconds_since_epoch', at),
                              _nanoseconds(entry, 'duration', 'nanoseconds', at),
                              _get(entry, 'message_count', int, at)))
    paths = _get(info, 'relative_file_paths', list, where)
    if paths != [f.path for f in files]:
        raise BagError(f'{where}.relative_file_paths: {paths!r} disagrees with files '
                       f'{[f.path for f in files]!r}')
    for key in ('compression_format', 'compression_mode'):
        if _get(info, key, str, where):
            raise BagError(f'{where}.{key}: {info[key]!r}; file/message compression is not '
                           'supported (MCAP chunk compression is)')
    custom = info.get('custom_data') or {}
    if not isinstance(custom, Mapping):
        raise BagError(f'{where}.custom_data: {custom!r} is not a map')
    metadata = BagMetadata(topics, files,
                           _nanoseconds(info, 'starting_time', 'nanoseconds_since_epoch', where),
                           _nanoseconds(info, 'duration', 'nanoseconds', where),
                           _get(info, 'ros_distro', str, where),
                           {str(k): str(v) for k, v in custom.items()}, version)
    count = _get(info, 'message_count', int, where)
    if count != metadata.message_count:
        raise BagError(f'{where}.message_count: {count}, but the topics count '
                       f'{metadata.message_count}')
    if sum(f.message_count for f in files) != count:
        raise BagError(f'{where}.files: message counts add up to '
                       f'{sum(f.message_count for f in files)}, message_count is {count}')
    return metadata


def read_metadata(directory: Path) -> BagMetadata:
    """Parse and check ``DIR/metadata.yaml``; BagError names the file and the field."""
    path = Path(directory) / METADATA_FILE
    try:
        text = path.read_text('utf-8')
    except FileNotFoundError:
        raise BagError(f'{path}: no such file (not a rosbag2 bag directory; '
                       f'`tdc bag recover {directory}` rebuilds it from the .mcap files)'
                       ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise BagError(f'{path}: cannot read ({exc})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        line = f' line {mark.line + 1}' if mark is not None else ''
        raise BagError(f'{path}:{line} is not valid YAML') from None
    return parse_metadata(data, str(path))
