"""``tdc bag info``: what ``ros2 bag info`` prints (Jazzy), line for line, then our extras.

The first part follows rosbag2_py's ``format_bag_metadata.cpp`` (Jazzy) as ``Info.print_output``
emits it: a leading empty line; labels padded to 19 columns, continuation lines indented 19;
sizes in B (no decimals) or KiB/MiB/GiB/TiB with one; times as local ``%b %e %Y
%H:%M:%S.<ns>`` and ``(<s>.<ns>)``; ``unknown`` for an empty distro; topics sorted by name;
service-event topics (``…/_service_event`` of a ``pkg/srv/X_Event`` type) listed under
``Service information`` (indented 21) and not counted in ``Messages``. Below it, after an
empty line: the metadata version, compression and per-file sizes and counts (checked against
the files: every message is read).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

from tdc_control.bag.metadata import BagMetadata, TopicInfo
from tdc_control.bag.reader import BagReader

INDENT = 19
SERVICE_EVENT_SUFFIX = '/_service_event'
_SERVICE_EVENT_TYPE = re.compile(r'^[^/]+/srv/.+_Event$')


def size_text(n: int) -> str:
    """``format_file_size``: 1024-based units, no decimals for bytes, one otherwise."""
    size, index = float(n), 0
    units = ('B', 'KiB', 'MiB', 'GiB', 'TiB')
    while size >= 1024 and index < 4:
        size /= 1024
        index += 1
    return f'{size:.0f} {units[index]}' if index == 0 else f'{size:.1f} {units[index]}'


def _seconds(ns: int) -> str:
    return f'{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}'


def time_text(ns: int) -> str:
    """``format_time_point``: local date and time with nanoseconds, then seconds since epoch."""
    moment = time.localtime(ns // 1_000_000_000)
    return (f'{time.strftime("%b %e %Y", moment)} {time.strftime("%H:%M:%S", moment)}.'
            f'{ns % 1_000_000_000:09d} ({_seconds(ns)})')


def is_service_event(topic: TopicInfo) -> bool:
    """rosbag2_cpp's ``is_service_event_topic``."""
    return (topic.name.endswith(SERVICE_EVENT_SUFFIX)
            and _SERVICE_EVENT_TYPE.match(topic.type) is not None)


def _joined(items: list[str], indent: int) -> str:
    if not items:
        return '\n'
    return items[0] + '\n' + ''.join(' ' * indent + item + '\n' for item in items[1:])


def ros2_bag_info_text(meta: BagMetadata, bag_size: int) -> str:
    """Exactly what ``ros2 bag info`` writes to stdout for this metadata."""
    topics = sorted(meta.topics, key=lambda t: t.name)
    services = [t for t in topics if is_service_event(t)]
    plain = [t for t in topics if not is_service_event(t)]
    text = '\n'
    text += 'Files:             ' + _joined(meta.paths, INDENT)
    text += f'Bag size:          {size_text(bag_size)}\n'
    text += f'Storage id:        {meta.storage_identifier}\n'
    text += f'ROS Distro:        {meta.ros_distro or "unknown"}\n'
    text += f'Duration:          {_seconds(meta.duration_ns)}s\n'
    text += f'Start:             {time_text(meta.starting_time_ns)}\n'
    text += f'End:               {time_text(meta.starting_time_ns + meta.duration_ns)}\n'
    text += (f'Messages:          '
             f'{meta.message_count - sum(t.message_count for t in services)}\n')
    text += 'Topic information: ' + _joined(
        [f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
         f'Serialization Format: {t.serialization_format}' for t in plain], INDENT)
    text += f'Service:           {len(services)}\n'
    text += 'Service information: '
    if services:
        text += _joined(
            [f'Service: {t.name[:-len(SERVICE_EVENT_SUFFIX)]} | '
             f'Type: {t.type[:-len("_Event")]} | Event Count: {t.message_count} | '
             f'Serialization Format: {t.serialization_format}' for t in services], INDENT + 2)
    return text + '\n'          # print_output's std::endl


def bag_info(path: str | Path) -> str:
    reader = BagReader(path)
    reader.verify()
    meta = reader.metadata
    sizes = [p.stat().st_size for p in reader.paths]
    text = ros2_bag_info_text(meta, sum(sizes))
    compression = (f'{meta.compression_format} ({meta.compression_mode.lower()})'
                   if meta.compression_mode.lower() in ('file', 'message') else 'none')
    extras = [f'{"Bag version:":<{INDENT}}{meta.version}',
              f'{"Compression:":<{INDENT}}{compression}',
              f'{"File sizes:":<{INDENT}}' + _joined(
                  [f'{p.name}: {size_text(s)} ({s} bytes), {f.message_count} messages'
                   for p, s, f in zip(reader.paths, sizes, meta.files)], INDENT).rstrip('\n')]
    return text + '\n' + '\n'.join(extras)
