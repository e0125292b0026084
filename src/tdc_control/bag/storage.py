"""One bag file of either storage Jazzy's rosbag2 reads: MCAP (the ``mcap`` library) or sqlite3
(``rosbags``' reader), plain or zstd-compressed as a whole (``NAME.mcap.zstd``, compression mode
``file``) or message by message (mode ``message``: each message's bytes are one zstd frame).

:func:`open_file` gives a :class:`StorageFile`: ``contents()`` (per topic: type, count, QoS as
version-9 maps, type hash; time range; the ``rosbag2`` metadata an MCAP file embeds) and
``messages()`` in log-time order. A damaged file is a :class:`~.metadata.BagError` naming it.
"""

from __future__ import annotations

import shutil
import struct
import tempfile
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Message, Schema, Statistics
from mcap.stream_reader import StreamReader
from mcap.summary import Summary

from tdc_control.bag.metadata import BagError, BagMetadata, load_metadata_text, parse_qos_profiles

# What the mcap library raises on damaged input besides its own McapError (zstandard's
# ZstdError, when a chunk fails to decompress, is an Exception subclass caught via these).
_ERRORS: list[type[BaseException]] = [
    McapError, struct.error, ValueError, KeyError, EOFError, zlib.error, IndexError,
    MemoryError, OSError, AssertionError, TypeError, UnicodeDecodeError,
    OverflowError]                 # a corrupt length too large for an index
try:
    import zstandard
    _ERRORS.append(zstandard.ZstdError)
except ImportError:  # pragma: no cover - zstandard comes with mcap's zstd support
    pass
DAMAGE = tuple(_ERRORS)

MCAP_MAGIC = b'\x89MCAP0\r\n'
# a Footer record (opcode, length, summary start, summary offset start, CRC) and the magic
FOOTER_AND_MAGIC = 1 + 8 + 8 + 8 + 4 + 8
SQLITE_MAGIC = b'SQLite format 3\x00'
ZSTD_MAGIC = b'\x28\xb5\x2f\xfd'
SUFFIXES = {'.mcap': 'mcap', '.db3': 'sqlite3'}
COMPRESSED_SUFFIX = '.zstd'


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int
    sequence: int


@dataclass
class TopicContents:
    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: list[dict[str, Any]]
    type_hash: str
    count: int = 0
    definition: bytes = b''


@dataclass
class FileContents:
    path: Path
    storage: str
    topics: dict[str, TopicContents] = field(default_factory=dict)
    start_ns: int = 0
    end_ns: int = 0
    embedded: BagMetadata | None = None

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())


def storage_of(path: Path, hint: str | None = None) -> tuple[str, bool]:
    """(storage id, whether the file is zstd-compressed as a whole) of ``path``: by its name
    (``.mcap``, ``.db3``, + ``.zstd``), else by its first bytes, else ``hint``."""
    name = path.name
    compressed = name.endswith(COMPRESSED_SUFFIX)
    if compressed:
        name = name[:-len(COMPRESSED_SUFFIX)]
    suffix = Path(name).suffix
    if suffix in SUFFIXES:
        return SUFFIXES[suffix], compressed
    try:
        with open(path, 'rb') as stream:
            head = stream.read(16)
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror})') from None
    if head.startswith(MCAP_MAGIC):
        return 'mcap', False
    if head.startswith(SQLITE_MAGIC):
        return 'sqlite3', False
    if head.startswith(ZSTD_MAGIC) and hint:
        return hint, True
    if hint:
        return hint, compressed
    raise BagError(f'{path}: neither an MCAP (.mcap) nor a sqlite3 (.db3) rosbag2 file')


class StorageFile:
    """One bag file, opened for reading (``close()`` removes a decompressed copy)."""

    def __init__(self, path: Path, storage: str, compressed: bool = False,
                 message_compression: bool = False) -> None:
        self.path = path
        self.storage = storage
        self.message_compression = message_compression
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self.source = path
        if compressed:
            self.source = self._decompress(path)

    def _decompress(self, path: Path) -> Path:
        import zstandard
        self._tmp = tempfile.TemporaryDirectory(prefix='tdc_bag_')
        target = Path(self._tmp.name) / path.name[:-len(COMPRESSED_SUFFIX)]
        try:
            with open(path, 'rb') as src, open(target, 'wb') as dst:
                with zstandard.ZstdDecompressor().stream_reader(src) as reader:
                    shutil.copyfileobj(reader, dst)
        except zstandard.ZstdError as exc:
            self.close()
            raise BagError(f'{path}: not a complete zstd-compressed file ({exc})') from None
        except OSError as exc:
            self.close()
            raise BagError(f'{path}: cannot decompress ({exc.strerror}: '
                           f'{exc.filename or target})') from None
        return target

    def close(self) -> None:
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> StorageFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _data(self, data: bytes) -> bytes:
        if not self.message_compression:
            return data
        import zstandard
        try:
            return bytes(zstandard.ZstdDecompressor().decompressobj().decompress(data))
        except zstandard.ZstdError as exc:
            raise BagError(f"{self.path}: a message is not zstd-compressed as the bag's "
                           f'compression_mode message says ({exc})') from None

    # ------------------------------------------------------------------ contents
    def contents(self) -> FileContents:
        if self.storage == 'mcap':
            return self._mcap_contents()
        return self._sqlite_contents()

    def _mcap_contents(self) -> FileContents:
        try:
            with open(self.source, 'rb') as stream:
                reader = make_reader(stream)
                summary = reader.get_summary()
                embedded = None
                if summary is not None and summary.metadata_indexes:
                    for record in reader.iter_metadata():
                        if record.name == 'rosbag2':
                            embedded = record.metadata.get('serialized_metadata')
        except DAMAGE as exc:
            raise BagError(f'{self.path}: truncated or corrupt MCAP file ({type(exc).__name__}: '
                           f'{exc}); `tdc bag recover` salvages it') from None
        if summary is None or not _complete(summary):
            summary = self._scanned_summary()
        assert summary.statistics is not None
        contents = FileContents(self.path, 'mcap',
                                start_ns=summary.statistics.message_start_time,
                                end_ns=summary.statistics.message_end_time)
        if embedded:
            try:
                contents.embedded = load_metadata_text(
                    f'rosbag2_bagfile_information:\n{_indent(embedded)}', f'{self.path} (rosbag2 '
                    'metadata record)')
            except BagError:
                contents.embedded = None    # informative only: the channels are the truth
        counts = summary.statistics.channel_message_counts
        for channel_id, channel in sorted(summary.channels.items()):
            schema = summary.schemas.get(channel.schema_id)
            type_name = schema.name if schema is not None else ''
            topic = contents.topics.get(channel.topic)
            if topic is not None and topic.type != type_name:
                raise BagError(f'{self.path}: topic {channel.topic} has two types, '
                               f'{topic.type} and {type_name}')
            if topic is None:
                topic = contents.topics[channel.topic] = TopicContents(
                    channel.topic, type_name, channel.message_encoding,
                    parse_qos_profiles(channel.metadata.get('offered_qos_profiles', ''),
                                       f'{self.path}: channel {channel.topic} '
                                       'offered_qos_profiles'),
                    channel.metadata.get('topic_type_hash', ''),
                    definition=schema.data if schema is not None else b'')
            topic.count += counts.get(channel_id, 0)
        unknown = set(counts) - set(summary.channels)
        if unknown:
            raise BagError(f'{self.path}: statistics name channel(s) {sorted(unknown)}, which '
                           'the file does not declare')
        return contents

    def _scanned_summary(self) -> Summary:
        """The summary a complete MCAP file left out (some writers write none, or no
        statistics), by reading it through once: its schemas, channels, message counts and
        time range. A file that does not end in a footer and the magic is unfinished: that
        one is for ``tdc bag recover``."""
        with open(self.source, 'rb') as stream:
            stream.seek(0, 2)
            size = stream.tell()
            stream.seek(max(size - FOOTER_AND_MAGIC, 0))
            tail = stream.read()
        if (len(tail) != FOOTER_AND_MAGIC or tail[-8:] != MCAP_MAGIC
                or tail[0] != Opcode.FOOTER):
            raise BagError(f'{self.path}: MCAP file has no summary and no footer (an '
                           'unfinished recording); `tdc bag recover` salvages it')
        summary = Summary()
        counts: dict[int, int] = {}
        start, end = None, None
        try:
            with open(self.source, 'rb') as stream:
                for record in StreamReader(stream, validate_crcs=True).records:
                    if isinstance(record, Schema):
                        summary.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        summary.channels[record.id] = record
                    elif isinstance(record, Message):
                        counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                        start = record.log_time if start is None else min(start,
                                                                          record.log_time)
                        end = record.log_time if end is None else max(end, record.log_time)
        except DAMAGE as exc:
            raise BagError(f'{self.path}: corrupt MCAP file without a summary '
                           f'({type(exc).__name__}: {exc}); `tdc bag recover` salvages it'
                           ) from None
        summary.statistics = Statistics(
            message_count=sum(counts.values()), schema_count=len(summary.schemas),
            channel_count=len(summary.channels), attachment_count=0, metadata_count=0,
            chunk_count=0, message_start_time=start or 0, message_end_time=end or 0,
            channel_message_counts=counts)
        return summary

    def _sqlite_reader(self) -> Any:
        from rosbags.rosbag2.errors import ReaderError
        from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
        reader = Sqlite3Reader(self.source)
        try:
            reader.open()
        except (ReaderError, OSError) as exc:
            raise BagError(f'{self.path}: not a readable rosbag2 sqlite3 file ({exc})') from None
        return reader

    def _sqlite_contents(self) -> FileContents:
        from rosbags.rosbag2.metadata import dump_qos_v9
        reader = self._sqlite_reader()
        try:
            contents = FileContents(self.path, 'sqlite3')
            if reader.metadata.message_count:
                contents.start_ns = reader.metadata.start_time
                contents.end_ns = reader.metadata.end_time - 1
            for conn in reader.connections:
                topic = contents.topics.get(conn.topic)
                if topic is None:
                    topic = contents.topics[conn.topic] = TopicContents(
                        conn.topic, conn.msgtype, conn.ext.serialization_format,
                        parse_qos_profiles(dump_qos_v9(conn.ext.offered_qos_profiles),
                                           f'{self.path}: topic {conn.topic} QoS'),
                        conn.digest or '', definition=conn.msgdef.data.encode())
                topic.count += conn.msgcount
        finally:
            reader.close()
        return contents

    # ------------------------------------------------------------------ messages
    def messages(self, topics: list[str] | None = None) -> Iterator[BagMessage]:
        """The file's messages (of ``topics``, if given) in log-time order (CRCs checked)."""
        if self.storage == 'mcap':
            yield from self._mcap_messages(topics)
        else:
            yield from self._sqlite_messages(topics)

    def _mcap_messages(self, topics: list[str] | None) -> Iterator[BagMessage]:
        try:
            with open(self.source, 'rb') as stream:
                reader = make_reader(stream, validate_crcs=True)
                summary = reader.get_summary()
                if not _complete(summary):
                    # written without a (complete) summary: read through in file order,
                    # which is log-time order for every writer seen (streamed); only a file
                    # whose log times go back is held in memory to be sorted (the summary's
                    # indexes are what the seeking reader orders by)
                    stream.seek(0)
                    in_order = _log_times_in_file_order(stream, topics)
                    stream.seek(0)
                    linear = NonSeekingReader(stream, validate_crcs=True)
                    # (log_time_order=False: the library's default sorts, in memory)
                    found: Iterable[tuple[Any, Any, Any]] = linear.iter_messages(
                        topics=topics, log_time_order=False)
                    if not in_order:
                        found = _sorted_by_log_time(found)
                else:
                    found = reader.iter_messages(topics=topics, log_time_order=True)
                for schema, channel, message in found:
                    yield BagMessage(channel.topic, schema.name if schema else '',
                                     self._data(message.data), message.log_time,
                                     message.publish_time, message.sequence)
        except DAMAGE as exc:
            raise BagError(f'{self.path}: corrupt MCAP data ({type(exc).__name__}: {exc})'
                           ) from None

    def _sqlite_messages(self, topics: list[str] | None) -> Iterator[BagMessage]:
        reader = self._sqlite_reader()
        try:
            wanted = [c for c in reader.connections if topics is None or c.topic in topics]
            if not wanted:
                return
            for conn, stamp, data in reader.messages(wanted):
                yield BagMessage(conn.topic, conn.msgtype, self._data(bytes(data)), stamp,
                                 stamp, 0)
        except Exception as exc:   # apsw and rosbags raise assorted errors on a damaged file
            if isinstance(exc, BagError):
                raise
            raise BagError(f'{self.path}: corrupt sqlite3 data ({type(exc).__name__}: {exc})'
                           ) from None
        finally:
            reader.close()


def _sorted_by_log_time(found: Iterable[tuple[Any, Any, Any]]) -> list[tuple[Any, Any, Any]]:
    """(schema, channel, message) triples in log-time order, in memory."""
    return sorted(found, key=lambda item: item[2].log_time)


def _log_times_in_file_order(stream: Any, topics: list[str] | None) -> bool:
    """True if the messages (of ``topics``) of the MCAP ``stream`` come in nondecreasing log
    time (one pass, nothing kept)."""
    last = -1
    for _, _, message in NonSeekingReader(stream, validate_crcs=True).iter_messages(
            topics=topics, log_time_order=False):
        if message.log_time < last:
            return False
        last = message.log_time
    return True


def _complete(summary: Summary | None) -> bool:
    """A summary to read the file by: statistics and channels (some writers leave them out;
    :meth:`StorageFile._scanned_summary` then reads the file through)."""
    return summary is not None and summary.statistics is not None and bool(summary.channels)


def _indent(text: str) -> str:
    return ''.join(f'  {line}\n' for line in text.splitlines())


def open_file(path: Path, storage_hint: str | None = None, compression_mode: str = ''
              ) -> StorageFile:
    """Open ``path`` for reading; ``compression_mode`` is the bag's (``file``/``message``)."""
    if not path.is_file():
        raise BagError(f'{path}: listed in metadata.yaml but missing' if storage_hint else
                       f'{path}: no such file')
    storage, compressed = storage_of(path, storage_hint)
    mode = compression_mode.lower()
    return StorageFile(path, storage, compressed or mode == 'file', mode == 'message')
