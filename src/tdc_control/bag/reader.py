"""Read a rosbag2 bag as Jazzy's rosbag2 does: a directory (``metadata.yaml`` of any version
1-9, MCAP or sqlite3 files, split, compressed per file or per message) or a single ``.mcap`` /
``.db3`` file; metadata checked against the files, messages in order.

Every problem (no bag, no or malformed metadata.yaml, a missing, truncated or corrupt file,
counts or topics disagreeing with metadata.yaml) is a :class:`BagError` whose one line names
the file and what is wrong; nothing is ever written.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from tdc_control.bag.metadata import (
    METADATA_FILE,
    BagError,
    BagMetadata,
    FileInfo,
    TopicInfo,
    read_metadata,
    resolve_file,
)
from tdc_control.bag.storage import (
    DAMAGE,
    BagMessage,
    FileContents,
    StorageFile,
    open_file,
)

__all__ = ['DAMAGE', 'BagMessage', 'BagReader', 'check_directory', 'metadata_from_contents']


def check_directory(directory: str | Path) -> Path:
    path = Path(directory)
    if not path.exists():
        raise BagError(f'{path}: no such bag directory')
    if not path.is_dir():
        raise BagError(f'{path}: not a directory (a rosbag2 bag is a directory holding '
                       'metadata.yaml and its files)')
    return path


def metadata_from_contents(contents: list[FileContents]) -> BagMetadata:
    """The metadata rosbag2 would have written for these files (topics in order of first
    appearance; QoS, type hash as the first file declaring a topic holds them)."""
    topics: dict[str, TopicInfo] = {}
    files = []
    for part in contents:
        for name, topic in part.topics.items():
            known = topics.get(name)
            if known is None:
                known = topics[name] = TopicInfo(name, topic.type, topic.offered_qos_profiles,
                                                 topic.type_hash, 0,
                                                 topic.serialization_format)
            elif known.type != topic.type:
                raise BagError(f'{part.path}: topic {name} has type {topic.type}, an earlier '
                               f'file has {known.type}')
            known.message_count += topic.count
        start = part.start_ns if part.message_count else 0
        files.append(FileInfo(part.path.name, start,
                              max(0, part.end_ns - start) if part.message_count else 0,
                              part.message_count))
    counted = [f for f in files if f.message_count]
    start = min((f.starting_time_ns for f in counted), default=0)
    end = max((f.starting_time_ns + f.duration_ns for f in counted), default=start)
    embedded = next((c.embedded for c in contents if c.embedded is not None), None)
    storage = contents[0].storage if contents else 'mcap'
    return BagMetadata(list(topics.values()), files, start, end - start,
                       embedded.ros_distro if embedded is not None else '',
                       dict(embedded.custom_data) if embedded is not None else {},
                       embedded.version if embedded is not None else 9, storage)


class BagReader:
    """Open a bag (directory or single file); ``messages()`` yields :class:`BagMessage` in
    log-time order, file by file."""

    def __init__(self, path: str | Path) -> None:
        path = Path(path)
        if not path.exists():
            raise BagError(f'{path}: no such bag directory or file')
        if path.is_file():
            if path.name == METADATA_FILE:
                path = path.parent
            else:
                self._open_single(path)
                return
        self.directory = path
        self.metadata: BagMetadata = read_metadata(path)
        meta = self.metadata
        self.paths = [resolve_file(path, p, meta.version) for p in meta.paths]
        self.topics: dict[str, TopicInfo] = {t.name: t for t in meta.topics}
        totals: dict[str, int] = {}
        contents = []
        for i, file_path in enumerate(self.paths):
            expected = meta.files[i].message_count if meta.files else None
            part = self._check_file(file_path, expected)
            contents.append(part)
            for topic in part.topics.values():
                totals[topic.name] = totals.get(topic.name, 0) + topic.count
        for info_topic in meta.topics:
            if totals.get(info_topic.name, 0) != info_topic.message_count:
                raise BagError(f'{self.directory}: topic {info_topic.name} has '
                               f'{totals.get(info_topic.name, 0)} messages in the bag files, '
                               f'metadata.yaml says {info_topic.message_count}')
        if not meta.files:      # versions < 5, or `ros2 bag reindex`'s `files: []`
            meta.files = metadata_from_contents(contents).files

    def _open_single(self, path: Path) -> None:
        self.directory = path.parent
        self.paths = [path]
        with open_file(path) as storage:
            contents = storage.contents()
        self.metadata = metadata_from_contents([contents])
        self.metadata.relative_file_paths = [path.name]
        self.topics = {t.name: t for t in self.metadata.topics}

    def open_file(self, path: Path) -> StorageFile:
        return open_file(path, self.metadata.storage_identifier, self.metadata.compression_mode)

    def _check_file(self, path: Path, expected: int | None) -> FileContents:
        """The file's contents against metadata.yaml."""
        with self.open_file(path) as storage:
            contents = storage.contents()
        if contents.storage != self.metadata.storage_identifier:
            raise BagError(f'{path}: is a {contents.storage} file, metadata.yaml says storage '
                           f'{self.metadata.storage_identifier}')
        for name, found in contents.topics.items():
            topic = self.topics.get(name)
            if topic is None:
                if not found.count:
                    continue
                raise BagError(f'{path}: holds topic {name} which metadata.yaml does not list')
            if topic.type != found.type:
                raise BagError(f'{path}: topic {name} has type {found.type}, metadata.yaml '
                               f'says {topic.type}')
        if expected is not None and contents.message_count != expected:
            raise BagError(f'{path}: holds {contents.message_count} messages, metadata.yaml '
                           f'says {expected}')
        return contents

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Every message (of ``topics``, if given) in log-time order, file by file."""
        wanted = None if topics is None else list(topics)
        for path in self.paths:
            yield from self.file_messages(path, wanted)

    def file_messages(self, path: Path, topics: list[str] | None = None
                      ) -> Iterator[BagMessage]:
        """The messages of one of the bag's files in log-time order (CRCs checked)."""
        with self.open_file(path) as storage:
            yield from storage.messages(topics)

    def verify(self) -> dict[str, int]:
        """Read every message (CRCs checked); the counts must be metadata.yaml's."""
        counts = {name: 0 for name in self.topics}
        for message in self.messages():
            if message.topic in counts:
                counts[message.topic] += 1
        for name, topic in self.topics.items():
            if counts[name] != topic.message_count:
                raise BagError(f'{self.directory}: topic {name}: read {counts[name]} '
                               f'messages, metadata.yaml says {topic.message_count}')
        return counts

    @property
    def size_bytes(self) -> int:
        return sum(p.stat().st_size for p in self.paths if p.is_file())

    def deserialise(self, message: BagMessage) -> Any:
        """The message as an rclpy message object (rclpy's own deserialiser)."""
        from rclpy.serialization import deserialize_message

        from tdc_control.bag.schema import message_class
        return deserialize_message(message.data, message_class(message.type))
