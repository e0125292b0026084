"""Read a rosbag2 MCAP bag: ``metadata.yaml`` checked against the files, messages in order.

Every problem (no directory, no or malformed metadata.yaml, a missing, truncated or corrupt
.mcap file, counts or topics disagreeing with metadata.yaml) is a :class:`BagError` whose one
line names the file and what is wrong; nothing is ever written.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader

from tdc_control.bag.metadata import BagError, BagMetadata, TopicInfo, read_metadata

# What the mcap library raises on damaged input besides its own McapError (zstandard's
# ZstdError, when a chunk fails to decompress, is an Exception subclass caught via these).
_ERRORS: list[type[BaseException]] = [
    McapError, struct.error, ValueError, KeyError, EOFError, zlib.error, IndexError,
    MemoryError, OSError, AssertionError, TypeError, UnicodeDecodeError]
try:
    import zstandard
    _ERRORS.append(zstandard.ZstdError)
except ImportError:  # pragma: no cover - zstandard comes with mcap's zstd support
    pass
DAMAGE = tuple(_ERRORS)


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int


def check_directory(directory: str | Path) -> Path:
    path = Path(directory)
    if not path.exists():
        raise BagError(f'{path}: no such bag directory')
    if not path.is_dir():
        raise BagError(f'{path}: not a directory (a rosbag2 bag is a directory holding '
                       'metadata.yaml and .mcap files)')
    return path


class BagReader:
    """Open a bag directory; ``messages()`` yields :class:`BagMessage` in log-time order."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = check_directory(directory)
        self.metadata: BagMetadata = read_metadata(self.directory)
        self.paths = [self.directory / f.path for f in self.metadata.files]
        self.topics: dict[str, TopicInfo] = {t.name: t for t in self.metadata.topics}
        totals: dict[str, int] = {}
        for path, info in zip(self.paths, self.metadata.files):
            for topic, count in self._check_file(path, info.message_count).items():
                totals[topic] = totals.get(topic, 0) + count
        for info_topic in self.metadata.topics:
            if totals.get(info_topic.name, 0) != info_topic.message_count:
                raise BagError(f'{self.directory}: topic {info_topic.name} has '
                               f'{totals.get(info_topic.name, 0)} messages in the .mcap files, '
                               f'metadata.yaml says {info_topic.message_count}')

    def _check_file(self, path: Path, expected: int) -> dict[str, int]:
        """The file's summary against metadata.yaml; its per-topic message counts."""
        if not path.is_file():
            raise BagError(f'{path}: listed in metadata.yaml but missing')
        try:
            with open(path, 'rb') as stream:
                summary = make_reader(stream).get_summary()
        except DAMAGE as exc:
            raise BagError(f'{path}: truncated or corrupt MCAP file ({type(exc).__name__}: '
                           f'{exc}); `tdc bag recover {self.directory}` salvages it') from None
        if summary is None or summary.statistics is None:
            raise BagError(f'{path}: MCAP file has no summary (unfinished recording?); '
                           f'`tdc bag recover {self.directory}` salvages it')
        counts: dict[str, int] = {}
        for channel_id, count in summary.statistics.channel_message_counts.items():
            channel = summary.channels.get(channel_id)
            if channel is None:
                raise BagError(f'{path}: statistics name channel {channel_id}, which the file '
                               'does not declare')
            type_name = summary.schemas[channel.schema_id].name if channel.schema_id else ''
            topic = self.topics.get(channel.topic)
            if topic is None:
                raise BagError(f'{path}: holds topic {channel.topic} which metadata.yaml does '
                               'not list')
            if topic.type != type_name:
                raise BagError(f'{path}: topic {channel.topic} has type {type_name}, '
                               f'metadata.yaml says {topic.type}')
            counts[channel.topic] = counts.get(channel.topic, 0) + count
        total = sum(counts.values())
        if total != expected or total != summary.statistics.message_count:
            raise BagError(f'{path}: holds {summary.statistics.message_count} messages, '
                           f'metadata.yaml says {expected}')
        return counts

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Every message (of ``topics``, if given) in log-time order, file by file."""
        wanted = None if topics is None else list(topics)
        for path in self.paths:
            yield from self.file_messages(path, wanted)

    def file_messages(self, path: Path, topics: list[str] | None = None
                      ) -> Iterator[BagMessage]:
        """The messages of one of the bag's files in log-time order (CRCs checked)."""
        try:
            with open(path, 'rb') as stream:
                reader = make_reader(stream, validate_crcs=True)
                for schema, channel, message in reader.iter_messages(
                        topics=topics, log_time_order=True):
                    yield BagMessage(channel.topic, schema.name if schema else '',
                                     message.data, message.log_time, message.publish_time,
                                     message.sequence)
        except DAMAGE as exc:
            raise BagError(f'{path}: corrupt MCAP data ({type(exc).__name__}: {exc})'
                           ) from None

    def verify(self) -> dict[str, int]:
        """Read every message (CRCs checked); the counts must be metadata.yaml's."""
        counts = {name: 0 for name in self.topics}
        for message in self.messages():
            counts[message.topic] += 1
        for name, topic in self.topics.items():
            if counts[name] != topic.message_count:
                raise BagError(f'{self.directory}: topic {name}: read {counts[name]} '
                               f'messages, metadata.yaml says {topic.message_count}')
        return counts

    def deserialise(self, message: BagMessage) -> Any:
        """The message as an rclpy message object (rclpy's own deserialiser)."""
        from rclpy.serialization import deserialize_message

        from tdc_control.bag.schema import message_class
        return deserialize_message(message.data, message_class(message.type))
