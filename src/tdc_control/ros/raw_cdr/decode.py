"""Decoding the tick path's messages from raw CDR: joint states (a layout cached per name
list) and effort commands, without message objects.
"""

from __future__ import annotations

import struct
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tdc_control.params import all_finite
from tdc_control.ros.raw_cdr.wire import (
    _STAMP,
    CDR_BE,
    CDR_LE,
    HEADER_SIZE,
    INT32_MAX,
    MAX_STRING_BYTES,
    NS_PER_S,
    CdrError,
)

Array = np.ndarray


LAYOUT_CACHE_SIZE = 4


@dataclass(frozen=True, slots=True)
class JointStateFields:
    """A JointState read in full: what ``deserialize_message`` gives, as Python values."""

    sec: int
    nanosec: int
    frame_id: str
    names: tuple[str, ...]
    position: Array
    velocity: Array
    effort: Array

    @property
    def stamp_ns(self) -> int:
        return self.sec * NS_PER_S + self.nanosec


class JointSample(NamedTuple):
    """One accepted joint_states message in the controller's joint order; ``velocity`` and
    ``effort`` are None when the message carries none (empty arrays). (A named tuple: built
    once per tick, it costs a third of a frozen dataclass.)"""

    stamp_ns: int
    position: Array
    velocity: Array | None
    effort: Array | None


# ----------------------------------------------------------------------------- reading
class _Reader:
    """Bounds-checked XCDR1 reader over ``data`` (offsets absolute, alignment relative to
    the end of the encapsulation header)."""

    def __init__(self, data: bytes | memoryview, from_serialize_message: bool = False) -> None:
        self.data = data
        self.slack_allowed = from_serialize_message
        if len(data) < HEADER_SIZE:
            raise CdrError('malformed', f'{len(data)} bytes: shorter than the 4-byte '
                                        'encapsulation header')
        kind = bytes(data[0:2])
        if kind == CDR_LE:
            self.order = '<'
        elif kind == CDR_BE:
            self.order = '>'
        else:
            raise CdrError('unsupported_encoding', f'encapsulation {kind.hex()}: expected '
                                                   '0001 (XCDR1 little endian) or 0000 (big)')
        self.offset = HEADER_SIZE
        self.slack = 0            # serialize_message's alignment of empty float64 sequences
        self._u32 = struct.Struct(self.order + 'I')

    def align(self, size: int) -> None:
        self.offset += -(self.offset - HEADER_SIZE) % size

    def _need(self, size: int, what: str) -> None:
        if self.offset + size > len(self.data):
            raise CdrError('malformed', f'{what}: needs {size} bytes at offset {self.offset}, '
                                        f'the buffer has {len(self.data)}')

    def uint32(self, what: str) -> int:
        self.align(4)
        self._need(4, what)
        value: int = self._u32.unpack_from(self.data, self.offset)[0]
        self.offset += 4
        return value

    def int32(self, what: str) -> int:
        value = self.uint32(what)
        return value - (1 << 32) if value > INT32_MAX else value

    def string(self, what: str) -> str:
        length = self.uint32(what)
        if length > MAX_STRING_BYTES:
            raise CdrError('malformed', f'{what}: length {length} > {MAX_STRING_BYTES}')
        if length == 0:                   # Fast CDR reads a zero length as the empty string
            return ''
        self._need(length, what)
        end = self.offset + length
        if self.data[end - 1] != 0:
            raise CdrError('malformed', f'{what}: string of length {length} not NUL-terminated')
        raw = bytes(self.data[self.offset:end - 1])
        if b'\x00' in raw:
            raise CdrError('malformed', f'{what}: NUL inside a string of length {length} (a '
                                        'length that lies)')
        self.offset = end
        try:
            return raw.decode('utf-8')
        except UnicodeDecodeError:
            raise CdrError('malformed', f'{what}: {raw!r} is not UTF-8') from None

    def string_sequence(self, what: str) -> tuple[str, ...]:
        count = self.uint32(what)
        if count * 4 > len(self.data) - self.offset:   # each string needs its length field
            raise CdrError('malformed', f'{what}: count {count} cannot fit in '
                                        f'{len(self.data) - self.offset} bytes')
        return tuple(self.string(f'{what}[{i}]') for i in range(count))

    def float64_sequence(self, what: str) -> tuple[int, int]:
        """(offset of the first float64, count); the reader moves past them."""
        count = self.uint32(what)
        # serialize_message's size estimate aligns the values to 8 at its own (drifted)
        # offset, empty or not; the message aligns them at its offset, and only if any.
        estimate = self.offset + self.slack
        self.slack += -(estimate - HEADER_SIZE) % 8
        if count:
            before = self.offset
            self.align(8)
            self.slack -= self.offset - before
        if count * 8 > len(self.data) - self.offset:
            raise CdrError('malformed', f'{what}: {count} float64 need {count * 8} bytes at '
                                        f'offset {self.offset}, the buffer has '
                                        f'{len(self.data)}')
        start = self.offset
        self.offset += count * 8
        return start, count

    def floats(self, start: int, count: int) -> Array:
        return np.frombuffer(self.data, dtype=self.order + 'f8', count=count,
                             offset=start).astype(float)

    def finish(self, what: str) -> None:
        extra = len(self.data) - self.offset
        if extra and not (self.slack_allowed and extra == self.slack):
            expected = f'0 or {self.slack}' if self.slack_allowed else '0'
            raise CdrError('malformed', f'{what}: {extra} bytes after the message (expected '
                                        f'{expected}): a length lies')


@dataclass(frozen=True, slots=True)
class _Parsed:
    """A full JointState parse with the offsets a layout needs."""

    fields: JointStateFields
    block_end: int          # end of the frame_id + name block (the layout key's end)
    counts_offset: int      # offset of the position count
    arrays: tuple[tuple[int, int], ...]   # (offset, count) of position, velocity, effort
    end: int
    slack: int


def _parse_joint_state(data: bytes | memoryview, from_serialize_message: bool = False
                       ) -> _Parsed:
    reader = _Reader(data, from_serialize_message)
    sec = reader.int32('header.stamp.sec')
    nanosec = reader.uint32('header.stamp.nanosec')
    frame_id = reader.string('header.frame_id')
    names = reader.string_sequence('name')
    block_end = reader.offset
    reader.align(4)
    counts_offset = reader.offset
    arrays = tuple(reader.float64_sequence(field) for field in ('position', 'velocity', 'effort'))
    reader.finish('JointState')
    position, velocity, effort = (reader.floats(start, count) for start, count in arrays)
    return _Parsed(JointStateFields(sec, nanosec, frame_id, names, position, velocity, effort),
                   block_end, counts_offset, arrays, reader.offset, reader.slack)


def parse_joint_state(data: bytes | memoryview, from_serialize_message: bool = False
                      ) -> JointStateFields:
    """Every field of a serialized JointState, validated; :class:`CdrError` if malformed."""
    return _parse_joint_state(data, from_serialize_message).fields


def parse_float64_multi_array(data: bytes | memoryview, from_serialize_message: bool = False
                              ) -> Array:
    """``data`` of a serialized Float64MultiArray (the layout is read and skipped)."""
    reader = _Reader(data, from_serialize_message)
    for i in range(reader.uint32('layout.dim')):
        reader.string(f'layout.dim[{i}].label')
        reader.uint32(f'layout.dim[{i}].size')
        reader.uint32(f'layout.dim[{i}].stride')
    reader.uint32('layout.data_offset')
    start, count = reader.float64_sequence('data')
    reader.finish('Float64MultiArray')
    return reader.floats(start, count)


# ----------------------------------------------------------------------------- decoding
@dataclass(frozen=True, slots=True)
class _FieldOffsets:
    """Where a known JointState keeps its values (see the module docstring)."""

    kind: bytes             # encapsulation bytes 0–1
    key: bytes              # data[12:block_end]: frame_id and the name block
    block_end: int
    counts: struct.Struct   # the three uint32 counts, from ``counts_offset``
    counts_offset: int
    expected_counts: tuple[int, int, int]
    size: int               # the message's size, and with serialize_message's slack
    size_with_slack: int
    stamp: struct.Struct
    dtype: str
    first: int              # offset of the first float64 of the block read at once
    length: int             # float64 elements in that block
    take: Array             # flat indices of the wanted values in that block
    parts: tuple[int, int, int]   # how many of ``take`` are position, velocity, effort
    swap: bool              # big-endian data: convert to native floats


class _FieldOffsetsCache:
    """The last few layouts, most recent first; a hit needs equal bytes and counts."""

    def __init__(self) -> None:
        self.layouts: list[_FieldOffsets] = []
        self.hits = 0
        self.misses = 0

    def find(self, data: bytes) -> _FieldOffsets | None:
        size = len(data)
        for layout in self.layouts:
            if ((size == layout.size or size == layout.size_with_slack)
                    and data[0:2] == layout.kind
                    and data[12:layout.block_end] == layout.key
                    and layout.counts.unpack_from(data, layout.counts_offset)
                    == layout.expected_counts):
                self.hits += 1
                return layout
        self.misses += 1
        return None

    def add(self, layout: _FieldOffsets) -> None:
        self.layouts.insert(0, layout)
        del self.layouts[LAYOUT_CACHE_SIZE:]


def _make_layout(data: bytes, parsed: _Parsed, wanted: tuple[Array | None, ...],
                 slack: bool) -> _FieldOffsets:
    """The layout of ``parsed``: ``wanted`` gives, per array (position, velocity, effort),
    the element indices to take in joint order (None: not taken)."""
    order = '<' if data[0:2] == CDR_LE else '>'
    used = [(start, idx) for (start, _), idx in zip(parsed.arrays, wanted)
            if idx is not None and idx.size]
    first = min((start for start, _ in used), default=parsed.end)
    last = max((start + 8 * (int(idx.max()) + 1) for start, idx in used), default=first)
    take = np.concatenate([(start - first) // 8 + idx for start, idx in used]
                          ) if used else np.zeros(0, dtype=np.intp)
    parts = tuple(0 if idx is None else idx.size for idx in wanted)
    # The three counts with the gaps between them: position count, [pad], position values,
    # velocity count, [pad], velocity values, effort count (alignment as parsed).
    fmt, cursor = order, parsed.counts_offset
    count_offsets = [parsed.counts_offset]
    for start, count in parsed.arrays[:2]:
        count_offsets.append(start + 8 * count if count else count_offsets[-1] + 4)
    for offset in count_offsets:
        fmt += f'{offset - cursor}x' + 'I' if offset > cursor else 'I'
        cursor = offset + 4
    counts = struct.Struct(fmt)
    return _FieldOffsets(
        kind=bytes(data[0:2]), key=bytes(data[12:parsed.block_end]),
        block_end=parsed.block_end, counts=counts, counts_offset=parsed.counts_offset,
        expected_counts=tuple(count for _, count in parsed.arrays),  # type: ignore[arg-type]
        size=parsed.end, size_with_slack=parsed.end + parsed.slack if slack else parsed.end,
        stamp=struct.Struct(order + 'iI'), dtype=order + 'f8', first=first,
        length=(last - first) // 8, take=take.astype(np.intp),
        parts=parts, swap=order == '>')  # type: ignore[arg-type]


def _gather(data: bytes, layout: _FieldOffsets) -> Array:
    """The wanted float64 values of ``data`` (laid out as ``layout``), native floats."""
    values = np.frombuffer(data, layout.dtype, layout.length, layout.first)[layout.take]
    return values.astype(float) if layout.swap else values


def _names_index(names: tuple[str, ...], joints: tuple[str, ...]) -> tuple[Array | None, str]:
    """Indices of ``joints`` in ``names`` (extra names allowed), or (None, reason)."""
    if len(set(names)) != len(names):
        return None, 'duplicate_names'
    where = {name: i for i, name in enumerate(names)}
    if any(joint not in where for joint in joints):
        return None, 'missing_joint'
    return np.array([where[joint] for joint in joints], dtype=np.intp), ''


class JointStateDecoder:
    """joint_states bytes → :class:`JointSample` in ``joints`` order, or a rejection reason.

    The message may name more joints than ``joints`` (they are ignored) in any order;
    ``position`` must have one value per name, ``velocity`` and ``effort`` one per name or
    none; the values of the controlled joints must be finite (``finite_only``; else they pass
    as they are). ``rejected`` counts every
    reason returned; ``cache.hits`` / ``cache.misses`` tell how often the fast path served.
    ``from_serialize_message``: see the module docstring (False for what DDS delivers).
    """

    def __init__(self, joints: Sequence[str], from_serialize_message: bool = False,
                 finite_only: bool = True) -> None:
        self.joints = tuple(joints)
        self.from_serialize_message = from_serialize_message
        # False: non-finite values pass, for the loop to judge by the fields its law reads
        # (tdc_control.loop.sample_rules: joint_state_broadcaster's NaN for a missing interface)
        self.finite_only = finite_only
        self.n = len(self.joints)
        self.cache = _FieldOffsetsCache()
        self.rejected: Counter[str] = Counter()

    def decode(self, data: bytes) -> JointSample | str:
        layout = self.cache.find(data)
        if layout is None:
            learnt = self._learn(data)
            if isinstance(learnt, str):
                self.rejected[learnt] += 1
                return learnt
            layout = learnt
        values = _gather(data, layout)
        if self.finite_only and not all_finite(values):
            self.rejected['non_finite'] += 1
            return 'non_finite'
        n = self.n
        sec, nanosec = layout.stamp.unpack_from(data, 4)
        _, velocities, efforts = layout.parts
        position = values[:n]
        velocity = values[n:2 * n] if velocities else None
        effort = values[n + velocities:2 * n + velocities] if efforts else None
        return JointSample(sec * NS_PER_S + nanosec, position, velocity, effort)

    def _learn(self, data: bytes) -> _FieldOffsets | str:
        try:
            parsed = _parse_joint_state(data, self.from_serialize_message)
        except CdrError as exc:
            return exc.reason
        fields = parsed.fields
        index, reason = _names_index(fields.names, self.joints)
        if index is None:
            return reason
        count = len(fields.names)
        if fields.position.size != count or fields.velocity.size not in (0, count) or (
                fields.effort.size not in (0, count)):
            return 'length_mismatch'
        layout = _make_layout(data, parsed, (
            index, index if fields.velocity.size else None, index if fields.effort.size else None),
            self.from_serialize_message)
        self.cache.add(layout)
        return layout


def peek_stamp_ns(data: bytes) -> int | None:
    """``header.stamp`` (ns) of a message that starts with a std_msgs/Header, read without
    parsing the rest: the stamp a rejected joint_states sample is counted under. None when
    the bytes are too short or not little-endian XCDR1."""
    if len(data) < HEADER_SIZE + 8 or data[:2] != CDR_LE:
        return None
    sec, nanosec = _STAMP.unpack_from(data, HEADER_SIZE)
    return sec * NS_PER_S + nanosec


class EffortCommandDecoder:
    """effort_commands bytes → effort in ``joints`` order (float array), or a reason.

    ``command_type`` ``joint_state``: a JointState naming exactly ``joints`` (any order) with
    one effort each; reasons as the plant node's: ``length_mismatch`` (names ≠ efforts),
    ``duplicate_names``, ``unknown_joint``, ``missing_joint``, ``non_finite``, ``malformed``.
    ``float64_multi_array``: ``data`` of exactly n values in joint order. :attr:`stamp_ns` is
    the stamp of the last accepted JointState command (None for Float64MultiArray).
    """

    def __init__(self, joints: Sequence[str], command_type: str = 'joint_state',
                 from_serialize_message: bool = False) -> None:
        if command_type not in ('joint_state', 'float64_multi_array'):
            raise ValueError(f'command_type: {command_type!r} must be joint_state or '
                             'float64_multi_array')
        self.joints = tuple(joints)
        self.from_serialize_message = from_serialize_message
        self.n = len(self.joints)
        self.command_type = command_type
        self.cache = _FieldOffsetsCache()
        self.rejected: Counter[str] = Counter()
        self.stamp_ns: int | None = None

    def decode(self, data: bytes) -> Array | str:
        result: Array | str
        if self.command_type == 'joint_state':
            result = self._joint_state(data)
        else:
            try:
                values = parse_float64_multi_array(data, self.from_serialize_message)
            except CdrError as exc:
                result = exc.reason
            else:
                result = values if values.size == self.n else 'length_mismatch'
        if not isinstance(result, str) and not all_finite(result):
            result = 'non_finite'
        if isinstance(result, str):
            self.rejected[result] += 1
        return result

    def _joint_state(self, data: bytes) -> Array | str:
        layout = self.cache.find(data)
        if layout is None:
            try:
                parsed = _parse_joint_state(data, self.from_serialize_message)
            except CdrError as exc:
                return exc.reason
            names = parsed.fields.names
            if len(names) != parsed.fields.effort.size:
                return 'length_mismatch'
            if len(set(names)) != len(names):
                return 'duplicate_names'
            if any(name not in self.joints for name in names):
                return 'unknown_joint'
            if len(names) != self.n:
                return 'missing_joint'
            index = np.array([names.index(joint) for joint in self.joints], dtype=np.intp)
            layout = _make_layout(data, parsed, (None, None, index),
                                  self.from_serialize_message)
            self.cache.add(layout)
        sec, nanosec = layout.stamp.unpack_from(data, 4)
        self.stamp_ns = sec * NS_PER_S + nanosec
        return _gather(data, layout)
