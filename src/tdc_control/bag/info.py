"""``tdc bag info``: what ``ros2 bag info`` prints, metadata.yaml checked against the files."""

from __future__ import annotations

import datetime
from pathlib import Path

from tdc_control.bag.reader import BagReader


def _size(n: float) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if n < 1024 or unit == 'GiB':
            return f'{n:.1f} {unit}' if unit != 'B' else f'{int(n)} B'
        n /= 1024
    return f'{n:.1f} GiB'


def _stamp(ns: int) -> str:
    moment = datetime.datetime.fromtimestamp(ns // 1_000_000_000, datetime.timezone.utc)
    return (f'{moment:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} '
            f'({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})')


def bag_info(directory: str | Path) -> str:
    reader = BagReader(directory)
    reader.verify()
    meta = reader.metadata
    sizes = [p.stat().st_size for p in reader.paths]
    label = 20
    lines = [
        f'{"Files:":<{label}}' + f'\n{"":<{label}}'.join(f.path for f in meta.files),
        f'{"Bag size:":<{label}}{_size(sum(sizes))}',
        f'{"Storage id:":<{label}}mcap',
        f'{"ROS Distro:":<{label}}{meta.ros_distro}',
        f'{"Duration:":<{label}}{meta.duration_ns / 1e9:.9f}s',
        f'{"Start:":<{label}}{_stamp(meta.starting_time_ns)}',
        f'{"End:":<{label}}{_stamp(meta.starting_time_ns + meta.duration_ns)}',
        f'{"Messages:":<{label}}{meta.message_count}',
    ]
    topics = [f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
              f'Serialization Format: {t.serialization_format}' for t in meta.topics]
    lines.append(f'{"Topic information:":<{label}}' + f'\n{"":<{label}}'.join(topics))
    lines.append(f'{"Service:":<{label}}0')
    lines.append(f'{"Service information:":<{label}}')
    lines.append(f'{"File sizes:":<{label}}' + f'\n{"":<{label}}'.join(
        f'{f.path}: {_size(s)} ({s} bytes), {f.message_count} messages'
        for f, s in zip(meta.files, sizes)))
    return '\n'.join(lines)
