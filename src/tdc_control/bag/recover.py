"""Salvage a damaged bag without ever losing a byte: ``tdc bag recover DIR``.

What counts as damage: a file that does not read completely (an MCAP file killed mid-write has
its header, complete chunks, perhaps a torn chunk and no summary; a chunk may be corrupt), or a
``metadata.yaml`` that is missing or disagrees with the files. A bag that reads completely is
intact whatever rosbag2 version wrote it: recover refuses it ("nothing to recover").

How: every damaged MCAP file is read record by record (:func:`salvage`); a record that does
not parse, or a chunk whose CRC or compression fails, is skipped and reading resynchronises on
the next chunk that parses with a valid CRC, so the chunks after a damaged one are kept; the
byte ranges lost are reported. Everything is built first in a staging directory inside the
bag (salvaged files written there, intact files linked), with a new version-9
``metadata.yaml`` (topics, QoS and type hashes from the files' channels, whatever version
wrote them), and that staged bag is read back completely by our reader and by ``rosbags``.
Only then are the originals moved aside (``NAME.orig``) and the new files moved in; intact
files are never touched. If anything fails (ENOSPC included), the staging directory is
removed and the bag is exactly as it was.
"""

from __future__ import annotations

import errno
import hashlib
import io
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, McapRecord, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from tdc_control.bag.metadata import (
    METADATA_FILE,
    BagError,
    BagMetadata,
    load_metadata_text,
    write_metadata,
)
from tdc_control.bag.reader import DAMAGE, BagReader, check_directory, metadata_from_contents
from tdc_control.bag.storage import (
    COMPRESSED_SUFFIX,
    MCAP_MAGIC,
    SUFFIXES,
    ZSTD_MAGIC,
    FileContents,
    open_file,
    storage_of,
)
from tdc_control.params import ConfigError
from tdc_control.params_files import read_text_file

STAGING = '.tdc_recover'
ORIGINAL_SUFFIX = '.orig'
_OPCODE_CHUNK = 0x06
_RECORD_HEADER = 9            # opcode (1) + length (8)


@dataclass
class Salvage:
    path: Path
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    lost: list[tuple[int, int]] = field(default_factory=list)     # [start, end) byte ranges
    complete: bool = False

    @property
    def lost_bytes(self) -> int:
        return sum(end - start for start, end in self.lost)


_RECORD_TYPES: dict[int, Any] = {0x01: Header, 0x02: Footer, 0x03: Schema, 0x04: Channel,
                                 0x06: Chunk, 0x0F: DataEnd}


def _parse(data: memoryview, pos: int) -> tuple[int, list[McapRecord]] | None:
    """The record at ``pos`` (a chunk broken up into its records, CRC checked): (end, records),
    or None when it does not parse."""
    if pos + _RECORD_HEADER > len(data):
        return None
    opcode = data[pos]
    length = int.from_bytes(data[pos + 1:pos + _RECORD_HEADER], 'little')
    end = pos + _RECORD_HEADER + length
    if end > len(data) or not 0x01 <= opcode <= 0x10:
        return None
    content = bytes(data[pos + _RECORD_HEADER:end])
    try:
        stream = ReadDataStream(io.BytesIO(content))
        if opcode == 0x05:
            return end, [Message.read(stream, length)]
        kind = _RECORD_TYPES.get(opcode)
        if kind is None:
            return end, []                     # index, statistics, metadata...: not needed
        record = kind.read(stream)
        if stream.count > length:
            return None
        if isinstance(record, Chunk):
            return end, breakup_chunk(record, validate_crc=True)
        return end, [record]
    except DAMAGE:
        return None


def _resync(data: memoryview, start: int) -> int:
    """The offset of the next chunk after ``start`` that parses with a valid CRC (or the end)."""
    raw = data.obj if isinstance(data.obj, bytes) else bytes(data)
    pos = start
    while True:
        pos = raw.find(bytes([_OPCODE_CHUNK]), pos + 1)
        if pos < 0:
            return len(data)
        if _parse(data, pos) is not None:
            return pos


def salvage(path: Path) -> Salvage:
    """Every record of ``path`` that parses, in file order, skipping damaged stretches."""
    result = Salvage(path)
    data = memoryview(path.read_bytes())
    pos = len(MCAP_MAGIC) if bytes(data[:len(MCAP_MAGIC)]) == MCAP_MAGIC else 0
    if pos == 0:
        result.lost.append((0, _resync(data, -1)))
        pos = result.lost[-1][1]
    while pos < len(data):
        parsed = _parse(data, pos)
        if parsed is None:
            resume = _resync(data, pos)
            result.lost.append((pos, resume))
            pos = resume
            continue
        pos, records = parsed
        for record in records:
            if isinstance(record, Header):
                result.header = record
            elif isinstance(record, Schema):
                result.schemas.setdefault(record.id, record)
            elif isinstance(record, Channel):
                result.channels.setdefault(record.id, record)
            elif isinstance(record, Message):
                result.messages.append(record)
            elif isinstance(record, Footer):
                trailing = bytes(data[pos:])
                result.complete = trailing == MCAP_MAGIC and not result.lost
                if trailing != MCAP_MAGIC:
                    result.lost.append((pos, len(data)))
                return result
    return result


def _index(path: Path) -> tuple[int, str]:
    match = re.search(r'_(\d+)\.(?:mcap|db3)(?:\.zstd)?$', path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _is_bag_file(path: Path) -> bool:
    name = path.name[:-len(COMPRESSED_SUFFIX)] if path.name.endswith(COMPRESSED_SUFFIX) else (
        path.name)
    return path.is_file() and not name.startswith('.') and Path(name).suffix in SUFFIXES


def _aside(path: Path) -> Path:
    """A free ``NAME.orig`` (``NAME.orig.1``, ...) to move ``path`` to."""
    target = path.with_name(path.name + ORIGINAL_SUFFIX)
    n = 0
    while target.exists() or target.is_symlink():
        n += 1
        target = path.with_name(f'{path.name}{ORIGINAL_SUFFIX}.{n}')
    return target


def _previous_metadata(directory: Path) -> BagMetadata | None:
    try:
        return load_metadata_text(read_text_file(directory / METADATA_FILE, 'bag metadata'),
                                  str(directory / METADATA_FILE))
    except (BagError, ConfigError):
        return None


def _readable(path: Path, storage: str | None, mode: str) -> FileContents | None:
    """The file's contents if every message of it reads (CRCs checked), else None."""
    try:
        with open_file(path, storage, mode) as storage_file:
            contents = storage_file.contents()
            count = sum(1 for _ in storage_file.messages())
    except BagError:
        return None
    return contents if count == contents.message_count else None


def _write_salvaged(part: Salvage, target: Path) -> int:
    """Write the salvaged records to ``target`` (schemas, channels, metadata verbatim);
    returns the number of messages written."""
    written = 0
    with open(target, 'xb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        header = part.header
        writer.start(profile=header.profile if header else 'ros2',
                     library=(header.library if header else '') + ' + tdc bag recover')
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        for old, schema in part.schemas.items():
            schema_ids[old] = writer.register_schema(schema.name, schema.encoding, schema.data)
        for old, channel in part.channels.items():
            if channel.schema_id and channel.schema_id not in schema_ids:
                continue
            channel_ids[old] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_ids.get(channel.schema_id, 0),
                dict(channel.metadata))
        for message in part.messages:
            channel_id = channel_ids.get(message.channel_id)
            if channel_id is None:
                continue
            writer.add_message(channel_id, message.log_time, message.data,
                               message.publish_time, message.sequence)
            written += 1
        writer.finish()
        stream.flush()
        os.fsync(stream.fileno())
    return written


def _check_with_rosbags(directory: Path, expected: dict[str, int]) -> None:
    from rosbags.rosbag2 import Reader
    counts = dict.fromkeys(expected, 0)
    try:
        with Reader(directory) as reader:
            for connection, _, _ in reader.messages():
                counts[connection.topic] = counts.get(connection.topic, 0) + 1
    except Exception as exc:   # rosbags raises assorted errors; any is a failed check
        raise BagError(f'{directory}: the recovered bag does not read with rosbags '
                       f'({type(exc).__name__}: {exc}); nothing was changed') from None
    if counts != expected:
        raise BagError(f'{directory}: rosbags reads {counts} from the recovered bag, expected '
                       f'{expected}; nothing was changed')


def _range_text(lost: list[tuple[int, int]]) -> str:
    return ', '.join(f'{a}-{b} ({b - a} bytes)' for a, b in lost)


def recover(path: str | Path) -> tuple[BagMetadata, list[str]]:
    """Rebuild the bag ``path``; returns its new metadata and one note per file."""
    directory = check_directory(path)
    found = sorted((p for p in directory.iterdir() if _is_bag_file(p)), key=_index)
    try:
        intact = BagReader(directory)
        intact.verify()
    except BagError:
        pass
    else:
        unlisted = [p.name for p in found if p.resolve() not in {q.resolve()
                                                                   for q in intact.paths}]
        if unlisted:       # e.g. killed after a split: metadata.yaml of the first file(s)
            return _recover(directory, found)
        meta = intact.metadata
        raise BagError(f'{directory}: the bag is intact (rosbag2 metadata version '
                       f'{meta.version}, storage {meta.storage_identifier}, '
                       f'{meta.message_count} messages); nothing to recover')
    return _recover(directory, found)


def _recover(directory: Path, found: list[Path]) -> tuple[BagMetadata, list[str]]:
    previous = _previous_metadata(directory)
    listed = ([directory / Path(p).name for p in previous.paths] if previous is not None
              else [])
    paths = [p for p in listed if p.is_file()] + [p for p in found if p not in listed]
    if not paths:
        raise BagError(f'{directory}: no .mcap or .db3 files to recover')
    paths, copies = _without_copies(paths)
    storage = previous.storage_identifier if previous is not None else None
    mode = previous.compression_mode.lower() if previous is not None else ''
    if previous is None and all(p.name.endswith(COMPRESSED_SUFFIX) for p in paths):
        mode = 'file'

    staging = directory / STAGING
    if staging.exists() or staging.is_symlink():
        shutil.rmtree(staging) if staging.is_dir() else staging.unlink()
    notes: list[str] = []
    replaced: list[Path] = []
    writing = staging
    try:
        staging.mkdir()
        contents: list[FileContents] = []
        for file_path in paths:
            readable = _readable(file_path, storage, mode)
            staged = staging / file_path.name
            if readable is not None:
                os.symlink(os.path.relpath(file_path, staging), staged)
                contents.append(readable)
                notes.append(f'{file_path.name}: intact, {readable.message_count} messages '
                             '(left as it is)')
                continue
            kind, compressed = storage_of(file_path, storage)
            if kind != 'mcap' or compressed:
                raise BagError(f'{file_path}: damaged, and only uncompressed MCAP files can be '
                               'salvaged; nothing was changed')
            part = salvage(file_path)
            writing = staged
            written = _write_salvaged(part, staged)
            writing = staging
            contents.append(_verified(staged, written, file_path))
            replaced.append(file_path)
            dropped = len(part.messages) - written
            notes.append(
                f'{file_path.name}: damaged; {written} messages salvaged'
                + (f', {dropped} dropped (their channel was in a lost stretch)' if dropped
                   else '')
                + (f'; lost bytes {_range_text(part.lost)}' if part.lost else
                   '; no summary (unfinished recording), no bytes lost'))
        if not any(c.message_count for c in contents):
            raise BagError(f'{directory}: no complete message in '
                           f'{", ".join(p.name for p in paths)}; nothing to recover')
        metadata = metadata_from_contents(contents)
        if previous is not None:
            metadata.ros_distro = previous.ros_distro or metadata.ros_distro
            metadata.custom_data = previous.custom_data or metadata.custom_data
            metadata.compression_format = previous.compression_format
            metadata.compression_mode = previous.compression_mode
        elif mode == 'file':
            metadata.compression_format, metadata.compression_mode = 'zstd', 'FILE'
        elif _message_compressed(staging, contents, metadata.storage_identifier):
            metadata.compression_format, metadata.compression_mode = 'zstd', 'MESSAGE'
        if metadata.storage_identifier not in {c.storage for c in contents} or len(
                {c.storage for c in contents}) > 1:
            raise BagError(f'{directory}: files of more than one storage '
                           f'({", ".join(sorted({c.storage for c in contents}))}); '
                           'nothing was changed')
        writing = staging / METADATA_FILE
        write_metadata(staging, metadata)
        writing = staging
        staged_bag = BagReader(staging)
        counts = staged_bag.verify()
        _check_with_rosbags(staging, counts)
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        what = ('no space left on device' if exc.errno == errno.ENOSPC else
                exc.strerror or str(exc))
        raise BagError(f'{exc.filename or writing}: {what} while writing the recovered bag; '
                       f'nothing was changed in {directory}') from None
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    # Commit: originals aside first (renames only: every original byte stays in the bag).
    for original in replaced:
        keep = _aside(original)
        os.rename(original, keep)
        os.rename(staging / original.name, original)
        notes.append(f'{original.name}: the damaged original is kept as {keep.name}')
    for copy, first in copies:
        keep = _aside(copy)
        os.rename(copy, keep)
        notes.append(f'{copy.name}: the same bytes as {first.name} (a copy), left out of the '
                     f'bag: its messages would be in it twice; kept as {keep.name}')
    metadata_path = directory / METADATA_FILE
    if metadata_path.exists():
        keep = _aside(metadata_path)
        os.rename(metadata_path, keep)
        notes.append(f'{METADATA_FILE}: the previous one is kept as {keep.name}')
    os.rename(staging / METADATA_FILE, metadata_path)
    shutil.rmtree(staging, ignore_errors=True)
    return metadata, notes


def _without_copies(paths: list[Path]) -> tuple[list[Path], list[tuple[Path, Path]]]:
    """``paths`` without the files that are byte for byte an earlier one (a copy made
    beside the original), and those as (copy, original)."""
    kept: list[Path] = []
    copies: list[tuple[Path, Path]] = []
    seen: dict[tuple[int, str], Path] = {}
    sizes = [p.stat().st_size for p in paths]
    for path, size in zip(paths, sizes):
        if sizes.count(size) > 1:
            with open(path, 'rb') as stream:
                key = (size, hashlib.file_digest(stream, 'sha256').hexdigest())
            if key in seen:
                copies.append((path, seen[key]))
                continue
            seen[key] = path
        kept.append(path)
    return kept, copies


def _verified(staged: Path, written: int, original: Path) -> FileContents:
    contents = _readable(staged, 'mcap', '')
    if contents is None or contents.message_count != written:
        raise BagError(f'{staged}: the salvaged copy of {original.name} does not read back '
                       f'({written} messages written); nothing was changed')
    contents.path = original
    return contents


def _message_compressed(staging: Path, contents: list[FileContents], storage: str) -> bool:
    """Whether the messages are zstd frames (rosbag2's message compression), judged by the
    first message of every non-empty file (CDR starts with its encapsulation header)."""
    firsts = []
    for part in contents:
        if not part.message_count:
            continue
        with open_file(staging / part.path.name, storage) as storage_file:
            firsts.append(next(iter(storage_file.messages()), None))
    return bool(firsts) and all(m is not None and m.data.startswith(ZSTD_MAGIC) for m in firsts)


__all__ = ['Salvage', 'recover', 'salvage']
