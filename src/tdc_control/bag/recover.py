"""Salvage a bag whose recording was killed (SIGKILL, power loss): ``tdc bag recover DIR``.

An unfinished MCAP file has its header, then complete chunks (the recorder writes and fsyncs
one every flush interval), then perhaps a partial chunk, and no summary. Reading it record
by record (the mcap library's ``StreamReader``) yields every schema, channel and message up to
the first incomplete or damaged record, where reading stops. The salvaged messages are
written to new files of the same names (schema text, QoS and type hash as the damaged file
held them), the damaged originals are kept as ``NAME.mcap.damaged``, and ``metadata.yaml`` is
written (atomically) for the result.
"""

from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from tdc_control.bag.metadata import BagError, BagMetadata
from tdc_control.bag.reader import DAMAGE, BagReader, check_directory
from tdc_control.bag.writer import BagWriter


@dataclass
class Salvage:
    path: Path
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    complete: bool = False
    problem: str = ''


def salvage(path: Path) -> Salvage:
    """Every complete record of ``path``, in file order, up to the first damaged one."""
    result = Salvage(path)
    try:
        with open(path, 'rb') as stream:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Schema):
                    result.schemas[record.id] = record
                elif isinstance(record, Channel):
                    result.channels[record.id] = record
                elif isinstance(record, Message):
                    result.messages.append(record)
        result.complete = True
    except DAMAGE as exc:
        result.problem = f'{type(exc).__name__}: {exc}'
    return result


def _index(path: Path) -> int:
    match = re.search(r'_(\d+)\.mcap$', path.name)
    return int(match.group(1)) if match else -1


def recover(directory: str | Path) -> tuple[BagMetadata, list[str]]:
    """Rebuild ``directory`` as a valid bag; returns its metadata and notes on what was done."""
    directory = check_directory(directory)
    try:
        reader = BagReader(directory)
        reader.verify()
        return reader.metadata, [f'{directory}: bag is complete, nothing to recover']
    except BagError:
        pass
    paths = sorted(directory.glob('*.mcap'), key=lambda p: (_index(p), p.name))
    if not paths:
        raise BagError(f'{directory}: no .mcap files to recover')
    salvaged = [salvage(p) for p in paths]
    if not any(s.messages for s in salvaged):
        raise BagError(f'{directory}: no complete message in '
                       f'{", ".join(p.name for p in paths)}; nothing to recover')
    work = directory / '.recover'
    if work.exists():
        shutil.rmtree(work)
    notes = []
    writer = BagWriter(work, compression='zstd', name=_prefix(paths[0]))
    try:
        for i, part in enumerate(salvaged):
            if i:
                writer.next_file()
            for channel in part.channels.values():
                _declare(writer, part, channel)
            for message in part.messages:
                owner = part.channels.get(message.channel_id)
                if owner is None:
                    continue
                writer.write(owner.topic, message.data, message.log_time,
                             message.publish_time, message.sequence)
            state = 'complete' if part.complete else f'damaged ({part.problem})'
            notes.append(f'{part.path.name}: {state}; {len(part.messages)} messages salvaged')
    finally:
        metadata = writer.close()
    # Replace the originals only now that the salvaged copy is complete on disk.
    for part, info in zip(salvaged, metadata.files):
        original = part.path
        keep = original.with_name(original.name + '.damaged')
        if not part.complete and not keep.exists():
            os.replace(original, keep)
        os.replace(work / info.path, directory / info.path)
    os.replace(work / 'metadata.yaml', directory / 'metadata.yaml')
    shutil.rmtree(work, ignore_errors=True)
    return metadata, notes


def _prefix(path: Path) -> str:
    return re.sub(r'_\d+\.mcap$', '', path.name) if _index(path) >= 0 else path.stem


def _declare(writer: BagWriter, part: Salvage, channel: Channel) -> None:
    schema = part.schemas.get(channel.schema_id)
    if schema is None:
        return
    try:
        offers: Any = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '')) or []
    except yaml.YAMLError:
        offers = []
    writer.add_topic(channel.topic, schema.name, offers if isinstance(offers, list) else [],
                     channel.metadata.get('topic_type_hash') or None,
                     schema.data.decode('utf-8', errors='replace'))
