"""Write a rosbag2 (Jazzy, storage ``mcap``) bag: ``DIR/DIR_0.mcap`` [``DIR_1.mcap`` …] and
``DIR/metadata.yaml``, with the ``mcap`` library's writer.

In each MCAP file, as ``rosbag2_storage_mcap`` writes it: profile ``ros2``; one schema per type
(encoding ``ros2msg``, the text of :func:`~tdc_control.bag.schema.message_definition`); one
channel per topic (message encoding ``cdr``, metadata ``offered_qos_profiles`` — the version-9
YAML list — and ``topic_type_hash``); messages with ``log_time`` = time received and
``publish_time`` = the publisher's source time; a ``rosbag2`` metadata record holding the bag's
metadata (``serialized_metadata``) before the summary.

Durability: every ``flush_interval_s`` the open chunk is closed, written and fsync'ed, so after
a crash everything older than that is complete on disk (``tdc bag recover``). A limit
(``max_size`` bytes, ``max_duration_s``) closes the file and continues in the next one, as
rosbag2's splitting does; every topic is declared again in the new file.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from tdc_control.bag import schema
from tdc_control.bag.metadata import (
    BagError,
    BagMetadata,
    FileInfo,
    TopicInfo,
    default_qos,
    dump,
    qos_yaml,
    write_metadata,
)

PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
LIBRARY = 'tdc_control bag writer (python mcap)'
CHUNK_SIZE = 768 * 1024          # rosbag2_storage_mcap's default McapWriterOptions.chunkSize
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'none': CompressionType.NONE}


def check_new_directory(directory: Path) -> Path:
    """``directory`` must not exist or be empty: a bag is never overwritten."""
    directory = Path(directory)
    if directory.exists() and (not directory.is_dir() or any(directory.iterdir())):
        raise BagError(f'{directory}: exists and is not empty; a bag is never overwritten, '
                       'choose another output directory')
    return directory


@dataclass
class _File:
    path: Path
    stream: IO[bytes]
    writer: Writer
    schemas: dict[str, int] = field(default_factory=dict)
    channels: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int = 0
    count: int = 0

    def info(self) -> FileInfo:
        start = self.start_ns or 0
        return FileInfo(self.path.name, start, max(0, self.end_ns - start), self.count)


class BagWriter:
    """Write messages (already-serialised CDR bytes) into a new bag directory."""

    def __init__(self, directory: str | Path, compression: str = 'zstd', max_size: int = 0,
                 max_duration_s: float = 0.0, flush_interval_s: float = 1.0,
                 chunk_size: int = CHUNK_SIZE, name: str | None = None) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f'compression: {compression!r} is not one of '
                           f'{", ".join(COMPRESSIONS)}')
        if max_size < 0 or max_duration_s < 0 or flush_interval_s <= 0:
            raise BagError(f'max_size {max_size!r}, max_duration {max_duration_s!r} must be '
                           f'>= 0 and flush_interval {flush_interval_s!r} > 0')
        self.directory = check_new_directory(Path(directory))
        self.directory.mkdir(parents=True, exist_ok=True)
        self.name = name or self.directory.resolve().name
        self._definitions: dict[str, str] = {}
        self.compression = COMPRESSIONS[compression]
        self.max_size = int(max_size)
        self.max_duration_ns = int(max_duration_s * 1e9)
        self.flush_interval_s = float(flush_interval_s)
        # A chunk stays in memory until closed: keep it well below the split size.
        self.chunk_size = min(chunk_size, max(1024, self.max_size // 4)) if max_size else (
            chunk_size)
        self.topics: dict[str, TopicInfo] = {}
        self.files: list[FileInfo] = []
        self._file: _File | None = None
        self._last_flush = time.monotonic()
        self._closed = False
        self._open_file()

    # ------------------------------------------------------------------ files
    def _open_file(self) -> None:
        path = self.directory / f'{self.name}_{len(self.files)}.mcap'
        stream = open(path, 'xb')
        writer = Writer(stream, chunk_size=self.chunk_size, compression=self.compression)
        writer.start(profile=PROFILE, library=LIBRARY)
        self._file = _File(path, stream, writer)
        for topic in self.topics.values():
            self._declare(topic)
        self.flush()

    def _close_file(self) -> None:
        f = self._file
        if f is None:
            return
        self._file = None
        metadata = self.metadata(extra=f.info())
        f.writer.add_metadata('rosbag2', {'serialized_metadata': dump(metadata.to_dict())})
        f.writer.finish()
        f.stream.flush()
        os.fsync(f.stream.fileno())
        f.stream.close()
        self.files.append(f.info())

    def _declare(self, topic: TopicInfo) -> None:
        f = self._file
        assert f is not None
        if topic.type not in f.schemas:
            f.schemas[topic.type] = f.writer.register_schema(
                topic.type, SCHEMA_ENCODING, self._definitions[topic.type].encode())
        f.channels[topic.name] = f.writer.register_channel(
            topic.name, MESSAGE_ENCODING, f.schemas[topic.type],
            {'offered_qos_profiles': qos_yaml(topic.offered_qos_profiles),
             'topic_type_hash': topic.type_description_hash})

    # ------------------------------------------------------------------ API
    def add_topic(self, name: str, type_name: str,
                  offered_qos_profiles: list[dict[str, Any]] | None = None,
                  type_hash: str | None = None, definition: str | None = None) -> None:
        """Declare a topic (once); its type's definition is read from the installed .msg
        unless given (``tdc bag recover`` keeps the one a file holds)."""
        if name in self.topics:
            if self.topics[name].type != type_name:
                raise BagError(f'topic {name}: already recorded as {self.topics[name].type}, '
                               f'not {type_name}')
            return
        type_name = schema.full_type_name(type_name)
        topic = TopicInfo(name, type_name, list(offered_qos_profiles or [default_qos()]),
                          type_hash or schema.type_hash(type_name))
        if type_name not in self._definitions:
            self._definitions[type_name] = (schema.message_definition(type_name)
                                            if definition is None else definition)
        self.topics[name] = topic
        self._declare(topic)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one message; ``data`` are the CDR bytes exactly as they go in the bag."""
        f = self._file
        if f is None:
            raise BagError(f'{self.directory}: bag already closed')
        # Split before writing, so that no empty file is left at the end.
        if f.count and ((self.max_size and f.stream.tell() >= self.max_size) or (
                self.max_duration_ns and f.start_ns is not None
                and log_time_ns - f.start_ns >= self.max_duration_ns)):
            self._split()
            f = self._file
            assert f is not None
        info = self.topics[topic]
        f.writer.add_message(f.channels[topic], log_time_ns, data,
                             log_time_ns if publish_time_ns is None else publish_time_ns,
                             sequence & 0xFFFFFFFF)
        info.message_count += 1
        if f.start_ns is None or log_time_ns < f.start_ns:
            f.start_ns = log_time_ns
        f.end_ns = max(f.end_ns, log_time_ns)
        f.count += 1
        self.flush_if_due()

    def next_file(self) -> None:
        """Close the current file and continue in the next one (``DIR_<n+1>.mcap``)."""
        self._split()

    def _split(self) -> None:
        self._close_file()
        self._open_file()

    def flush_if_due(self) -> None:
        if time.monotonic() - self._last_flush >= self.flush_interval_s:
            self.flush()

    def flush(self) -> None:
        """Write the open chunk and fsync: what was written so far survives a crash."""
        f = self._file
        if f is None:
            return
        f.writer.flush()
        os.fsync(f.stream.fileno())
        self._last_flush = time.monotonic()

    def metadata(self, extra: FileInfo | None = None) -> BagMetadata:
        files = self.files + ([extra] if extra is not None else [])
        counted = [f for f in files if f.message_count]
        start = min((f.starting_time_ns for f in counted), default=0)
        end = max((f.starting_time_ns + f.duration_ns for f in counted), default=start)
        return BagMetadata(list(self.topics.values()), files, start, end - start)

    def close(self) -> BagMetadata:
        """Finish the last file and write ``metadata.yaml`` (atomically)."""
        if self._closed:
            return self.metadata()
        self._closed = True
        self._close_file()
        metadata = self.metadata()
        write_metadata(self.directory, metadata)
        return metadata

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
