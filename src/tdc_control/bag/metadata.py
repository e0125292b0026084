"""rosbag2 ``metadata.yaml``: written in Jazzy's format (version 9), read in every format
Jazzy reads (versions 1-9), build, write atomically, read and check.

The layout written (``rosbag2_storage/metadata_io.cpp``, version 9)::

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

Reading follows ``rosbag2_storage/yaml.hpp`` (Jazzy): the fields each version has —
``compression_format``/``compression_mode`` from 3, ``offered_qos_profiles`` (a YAML string)
from 4, ``files`` from 5, ``custom_data`` from 6, ``type_description_hash`` from 7,
``ros_distro`` from 8, the QoS list as YAML (not a string) from 9 — and ``qos.cpp``: each
profile's enums are integers or strings, whatever the version says (detected per profile, as
rosbag2 does); durations are kept as stored (Foxy's three spellings of an infinite duration
are made infinite where they are used, for playback: ``qos.py``). Before
version 4, ``relative_file_paths`` are relative to the bag's parent directory. ``files`` may be
absent (before 5) or empty (``ros2 bag reindex``): the per-file figures then come from the
files themselves. Everything read is normalised to the version-9 form.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from tdc_control.params import ConfigError, UserError
from tdc_control.params_files import read_text_file

VERSION = 9
STORAGE = 'mcap'
STORAGES = ('mcap', 'sqlite3')
COMPRESSION_MODES = ('', 'none', 'file', 'message')
ROS_DISTRO = 'jazzy'
METADATA_FILE = 'metadata.yaml'
ROOT_KEY = 'rosbag2_bagfile_information'
INFINITE_SEC, INFINITE_NSEC = 9223372036, 854775807     # RMW_DURATION_INFINITE
QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic', 'unknown',
              'best_available')
# Infinite durations as Foxy-era middlewares reported them (rosbag2_storage qos.cpp).
FOXY_INFINITE = ((INFINITE_SEC, INFINITE_NSEC), (0x7FFFFFFF, 0xFFFFFFFF),
                 (0x7FFFFFFF, 0x7FFFFFFF))


class BagError(UserError, ValueError):
    """A bag (or its metadata) is missing, damaged or inconsistent, or a bag command's
    argument is wrong; the text says where. A :class:`~tdc_control.params.UserError`: the CLI
    prints it as one line, exit 2 (a ``ValueError`` for callers that catch those)."""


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
    storage_identifier: str = STORAGE
    compression_format: str = ''
    compression_mode: str = ''
    # As metadata.yaml lists them (``ros2 bag info`` prints these); writing: the files' paths.
    relative_file_paths: list[str] | None = None

    @property
    def paths(self) -> list[str]:
        return list(self.relative_file_paths if self.relative_file_paths is not None
                    else [f.path for f in self.files])

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics)

    def to_dict(self) -> dict[str, Any]:
        """The mapping under ``rosbag2_bagfile_information`` (also the MCAP ``rosbag2``
        metadata record's ``serialized_metadata``)."""
        return {
            'version': VERSION,
            'storage_identifier': self.storage_identifier,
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
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': self.paths,
            'files': [{'path': f.path,
                       'starting_time': {'nanoseconds_since_epoch': f.starting_time_ns},
                       'duration': {'nanoseconds': f.duration_ns},
                       'message_count': f.message_count} for f in self.files],
            'custom_data': dict(self.custom_data),
            'ros_distro': self.ros_distro,
        }


# libyaml's (C) safe loader and dumper where PyYAML was built with it, as its wheels are:
# the same documents, several times faster (a 3,000-topic bag's metadata and QoS strings took
# 20 s of a 33 s `tdc bag info` in the Python loader)
_SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
_SAFE_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


def load_yaml(text: str) -> Any:
    """``yaml.safe_load``, by libyaml where available."""
    return yaml.load(text, Loader=_SAFE_LOADER)


def dump(data: Any) -> str:
    return yaml.dump(data, Dumper=_SAFE_DUMPER, sort_keys=False, default_flow_style=False,
                     allow_unicode=True)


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


def _policy(profile: Mapping[str, Any], key: str, choices: tuple[str, ...], where: str) -> str:
    """A QoS enum as its version-9 string, from an integer (versions 4-8) or a string."""
    value = _get(profile, key, (int, str), where)
    if isinstance(value, bool):
        raise BagError(f'{where}.{key}: {value!r} is not an integer or a string')
    if isinstance(value, int):
        if not 0 <= value < len(choices):
            raise BagError(f'{where}.{key}: {value} is not one of 0..{len(choices) - 1} '
                           f'({", ".join(choices)})')
        return choices[value]
    if value not in choices:
        raise BagError(f'{where}.{key}: {value!r} is not one of {", ".join(choices)}')
    return str(value)


def _duration(profile: Mapping[str, Any], key: str, where: str) -> dict[str, int]:
    duration = _get(profile, key, Mapping, where)
    sec = _get(duration, 'sec', int, f'{where}.{key}')
    nsec = _get(duration, 'nsec', int, f'{where}.{key}')
    return {'sec': int(sec), 'nsec': int(nsec)}


def check_qos(profile: Any, where: str) -> dict[str, Any]:
    """One QoS map (any version's form), every field present and valid, as a version-9 map."""
    if not isinstance(profile, Mapping):
        raise BagError(f'{where}: {profile!r} is not a QoS map')
    return {
        'history': _policy(profile, 'history', HISTORY, where),
        'depth': int(_get(profile, 'depth', int, where)),
        'reliability': _policy(profile, 'reliability', RELIABILITY, where),
        'durability': _policy(profile, 'durability', DURABILITY, where),
        'deadline': _duration(profile, 'deadline', where),
        'lifespan': _duration(profile, 'lifespan', where),
        'liveliness': _policy(profile, 'liveliness', LIVELINESS, where),
        'liveliness_lease_duration': _duration(profile, 'liveliness_lease_duration', where),
        'avoid_ros_namespace_conventions': bool(
            _get(profile, 'avoid_ros_namespace_conventions', bool, where)),
    }


def parse_qos_profiles(value: Any, where: str) -> list[dict[str, Any]]:
    """``offered_qos_profiles`` as a list, a YAML string of a list (versions 4-8, MCAP channel
    metadata, sqlite3 ``topics`` table) or empty, as version-9 maps."""
    if isinstance(value, str):
        if not value.strip():
            return []
        try:
            value = load_yaml(value)
        except yaml.YAMLError:
            raise BagError(f'{where}: the YAML string does not parse') from None
        if value is None:
            return []
    if not isinstance(value, list):
        raise BagError(f'{where}: {value!r} is not a list of QoS maps (or a YAML string of one)')
    return [check_qos(q, f'{where}[{j}]') for j, q in enumerate(value)]


def _topic(entry: Any, version: int, at: str) -> TopicInfo:
    meta = _get(entry, 'topic_metadata', Mapping, at)
    tat = f'{at}.topic_metadata'
    profiles = (parse_qos_profiles(_get(meta, 'offered_qos_profiles', (str, list), tat),
                                   f'{tat}.offered_qos_profiles') if version >= 4 else [])
    type_hash = _get(meta, 'type_description_hash', str, tat) if version >= 7 else ''
    return TopicInfo(_get(meta, 'name', str, tat), _get(meta, 'type', str, tat), profiles,
                     type_hash, _get(entry, 'message_count', int, at),
                     _get(meta, 'serialization_format', str, tat))


def parse_metadata(data: Any, where: str) -> BagMetadata:
    """The ``rosbag2_bagfile_information`` of any version 1-9, normalised (see the module)."""
    info = _get(data, ROOT_KEY, Mapping, where)
    where = f'{where}: {ROOT_KEY}'
    version = _get(info, 'version', int, where)
    if not 1 <= version <= VERSION:
        raise BagError(f'{where}.version: {version}; rosbag2 Jazzy (and this reader) read '
                       f'versions 1 to {VERSION}')
    storage = _get(info, 'storage_identifier', str, where)
    if storage not in STORAGES:
        raise BagError(f'{where}.storage_identifier: {storage!r} is not one of '
                       f'{", ".join(STORAGES)}')
    topics = [_topic(entry, version, f'{where}.topics_with_message_count[{i}]')
              for i, entry in enumerate(_get(info, 'topics_with_message_count', list, where))]
    files = []
    for i, entry in enumerate(_get(info, 'files', list, where) if version >= 5 and (
            info.get('files') is not None) else []):
        at = f'{where}.files[{i}]'
        files.append(FileInfo(_get(entry, 'path', str, at),
                              _nanoseconds(entry, 'starting_time', 'nanoseconds_since_epoch', at),
                              _nanoseconds(entry, 'duration', 'nanoseconds', at),
                              _get(entry, 'message_count', int, at)))
    paths = _get(info, 'relative_file_paths', list, where)
    for i, path in enumerate(paths):
        if not isinstance(path, str) or not path:
            raise BagError(f'{where}.relative_file_paths[{i}]: {path!r} is not a file name')
    if files and [f.path for f in files] != paths:
        raise BagError(f'{where}.relative_file_paths: {paths!r} disagrees with files '
                       f'{[f.path for f in files]!r}')
    compression_format = compression_mode = ''
    if version >= 3:
        compression_format = _get(info, 'compression_format', str, where)
        compression_mode = _get(info, 'compression_mode', str, where)
    if compression_mode.lower() not in COMPRESSION_MODES:
        raise BagError(f'{where}.compression_mode: {compression_mode!r} is not one of '
                       'FILE, MESSAGE, NONE or empty')
    if compression_mode.lower() in ('file', 'message') and compression_format != 'zstd':
        raise BagError(f'{where}.compression_format: {compression_format!r}; rosbag2 '
                       'compresses with zstd only')
    custom = (info.get('custom_data') or {}) if version >= 6 else {}
    if not isinstance(custom, Mapping):
        raise BagError(f'{where}.custom_data: {custom!r} is not a map')
    distro = _get(info, 'ros_distro', str, where) if version >= 8 else ''
    metadata = BagMetadata(topics, files,
                           _nanoseconds(info, 'starting_time', 'nanoseconds_since_epoch', where),
                           _nanoseconds(info, 'duration', 'nanoseconds', where),
                           distro, {str(k): str(v) for k, v in custom.items()}, version,
                           storage, compression_format, compression_mode, list(paths))
    count = _get(info, 'message_count', int, where)
    if count != metadata.message_count:
        raise BagError(f'{where}.message_count: {count}, but the topics count '
                       f'{metadata.message_count}')
    if files and sum(f.message_count for f in files) != count:
        raise BagError(f'{where}.files: message counts add up to '
                       f'{sum(f.message_count for f in files)}, message_count is {count}')
    return metadata


def resolve_file(directory: Path, relative: str, version: int) -> Path:
    """Where a ``relative_file_paths`` entry is: before version 4 relative to the bag's parent
    (``bag/bag_0.db3``), since then to the bag directory (as rosbag2_cpp's reader resolves)."""
    directory = Path(directory)
    candidates = [directory / relative]
    if version < 4:
        candidates.insert(0, directory.parent / relative)
    candidates.append(directory / Path(relative).name)
    return next((c for c in candidates if c.is_file()), candidates[0])


def load_metadata_text(text: str, where: str) -> BagMetadata:
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        line = f' line {mark.line + 1}' if mark is not None else ''
        raise BagError(f'{where}:{line} is not valid YAML') from None
    return parse_metadata(data, where)


def read_metadata(directory: Path) -> BagMetadata:
    """Parse and check ``DIR/metadata.yaml``; BagError names the file and the field."""
    path = Path(directory) / METADATA_FILE
    if not os.path.lexists(path):
        raise BagError(f'{path}: no such file (not a rosbag2 bag directory; '
                       f'`tdc bag recover {directory}` rebuilds it from the bag files)')
    try:
        text = read_text_file(path, 'bag metadata')
    except ConfigError as exc:
        raise BagError(str(exc)) from None
    return load_metadata_text(text, str(path))
