"""Raw CDR codec for the tick path: joint states in, commands out, without message objects.

rclpy builds a Python message object for every sample it takes and serialises one for every
sample it publishes; at 1 kHz that is most of a node's time. A subscription created with
``raw=True`` hands over the serialized bytes, and ``Publisher.publish`` accepts bytes, so a
node can skip both. This module is what it needs, pure (no rclpy import):

* :class:`JointStateDecoder` (controller side): a ``sensor_msgs/JointState`` → stamp (ns) and
  position / velocity / effort in the controller's joint order, as numpy arrays, or the reason
  the message is rejected (the controller's reasons: ``duplicate_names``, ``missing_joint``,
  ``length_mismatch``, ``non_finite``; and ``malformed`` / ``unsupported_encoding`` for bytes
  that are not a well-formed XCDR1 JointState).
* :class:`EffortCommandDecoder` (plant side): ``effort_commands`` as JointState (name + effort)
  or ``std_msgs/Float64MultiArray`` → effort in the plant's joint order, with the plant node's
  reasons (``unknown_joint``, ``missing_joint``, ...).
* Encoders writing into one preallocated buffer: :class:`EffortCommandEncoder` (JointState
  with name + effort + stamp, or Float64MultiArray), :class:`JointStateEncoder` (name,
  position, velocity, effort, stamp), :class:`Float64MultiArrayEncoder` (a fixed layout:
  ``~/controller_state``) and :func:`encode_clock` (``rosgraph_msgs/Clock``).

Wire format (OMG XCDR1 "plain CDR", what Fast DDS sends for ROS 2 types): a 4-byte
encapsulation header (``00 01`` little endian, ``00 00`` big endian, 2 option bytes), then
the fields, each aligned to its size (4 for counts and string lengths, 8 for float64)
relative to the end of the header; a string is a uint32 length counting its NUL, the bytes
and the NUL; a sequence is a uint32 count and its elements. Padding bytes and bytes after
the message may be anything (rmw_fastrtps leaves them uninitialised), so they are never
compared or required to be zero. What DDS delivers (a ``raw=True`` take) ends exactly where
the message ends, and nothing else is accepted by default: a count that lies low leaves bytes
over. rclpy's ``serialize_message`` instead sizes its buffer as if every float64 sequence,
empty or not, were aligned to 8, and leaves the unused bytes after the message; with
``from_serialize_message=True`` exactly that slack (computed as it does) is accepted too.
(Slack bytes can hold a valid tail, so a lie inside such a buffer may read as another valid
message: bytes from DDS are the ones to decode strictly.) The nodes nevertheless decode with
``from_serialize_message=True``: a bag written by a script through ``serialize_message``
(the usual rosbag2_py recipe) holds such buffers, ``ros2 bag play`` publishes them as they
are, and rclpy's own deserialiser, which the nodes replaced, accepts them; a lie must then
also land exactly on that slack, and the counts are still checked against each other.

Decoding is fast for a name list seen before: the first message of a given ``header.frame_id``
+ ``name`` block is parsed and validated in full, and its layout (where the counts and the
float64 arrays sit, which element is which controlled joint) is cached under the bytes of that
block. A later message whose block is the same bytes and whose counts are the same is read
with one ``numpy.frombuffer`` and one gather; anything else (new names, other counts, a
truncated buffer, lengths that lie) falls back to the full parse, which rejects what is not
well formed. A cached layout is only ever used for bytes equal to those it was learnt from, so
a known layout never maps a value to the wrong joint.
"""

from __future__ import annotations

import struct
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tdc_control.params import all_finite

Array = np.ndarray

HEADER_SIZE = 4
CDR_BE = b'\x00\x00'
CDR_LE = b'\x00\x01'
# A joint name longer than this is not a name but a corrupt length (and would be copied).
MAX_STRING_BYTES = 1 << 16
LAYOUT_CACHE_SIZE = 4
NS_PER_S = 1_000_000_000
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1
_STAMP = struct.Struct('<iI')    # builtin_interfaces/Time, little endian


class CdrError(ValueError):
    """Bytes that are not a well-formed message; ``reason`` is the counter key."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f'{reason}: {detail}')
        self.reason = reason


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
class _Layout:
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


class _LayoutCache:
    """The last few layouts, most recent first; a hit needs equal bytes and counts."""

    def __init__(self) -> None:
        self.layouts: list[_Layout] = []
        self.hits = 0
        self.misses = 0

    def find(self, data: bytes) -> _Layout | None:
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

    def add(self, layout: _Layout) -> None:
        self.layouts.insert(0, layout)
        del self.layouts[LAYOUT_CACHE_SIZE:]


def _make_layout(data: bytes, parsed: _Parsed, wanted: tuple[Array | None, ...],
                 slack: bool) -> _Layout:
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
    return _Layout(
        kind=bytes(data[0:2]), key=bytes(data[12:parsed.block_end]),
        block_end=parsed.block_end, counts=counts, counts_offset=parsed.counts_offset,
        expected_counts=tuple(count for _, count in parsed.arrays),  # type: ignore[arg-type]
        size=parsed.end, size_with_slack=parsed.end + parsed.slack if slack else parsed.end,
        stamp=struct.Struct(order + 'iI'), dtype=order + 'f8', first=first,
        length=(last - first) // 8, take=take.astype(np.intp),
        parts=parts, swap=order == '>')  # type: ignore[arg-type]


def _gather(data: bytes, layout: _Layout) -> Array:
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
    none; the values of the controlled joints must be finite. ``rejected`` counts every
    reason returned; ``cache.hits`` / ``cache.misses`` tell how often the fast path served.
    ``from_serialize_message``: see the module docstring (False for what DDS delivers).
    """

    def __init__(self, joints: Sequence[str], from_serialize_message: bool = False) -> None:
        self.joints = tuple(joints)
        self.from_serialize_message = from_serialize_message
        self.n = len(self.joints)
        self.cache = _LayoutCache()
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
        if not all_finite(values):
            self.rejected['non_finite'] += 1
            return 'non_finite'
        n = self.n
        sec, nanosec = layout.stamp.unpack_from(data, 4)
        _, velocities, efforts = layout.parts
        position = values[:n]
        velocity = values[n:2 * n] if velocities else None
        effort = values[n + velocities:2 * n + velocities] if efforts else None
        return JointSample(sec * NS_PER_S + nanosec, position, velocity, effort)

    def _learn(self, data: bytes) -> _Layout | str:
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
        self.cache = _LayoutCache()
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


# ----------------------------------------------------------------------------- encoding
class _Writer:
    """Builds an XCDR1 little-endian message (padding zeroed) and notes offsets."""

    def __init__(self) -> None:
        self.buffer = bytearray(CDR_LE + b'\x00\x00')

    def align(self, size: int) -> None:
        self.buffer += bytes(-(len(self.buffer) - HEADER_SIZE) % size)

    def uint32(self, value: int) -> int:
        self.align(4)
        offset = len(self.buffer)
        self.buffer += struct.pack('<I', value)
        return offset

    def string(self, value: str) -> None:
        raw = value.encode('utf-8') + b'\x00'
        self.uint32(len(raw))
        self.buffer += raw

    def float64_sequence(self, count: int) -> int:
        """A sequence of ``count`` zeros; returns the offset of the first."""
        self.uint32(count)
        if count:
            self.align(8)
        offset = len(self.buffer)
        self.buffer += bytes(8 * count)
        return offset


def _stamp_parts(stamp_ns: int) -> tuple[int, int]:
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    if not INT32_MIN <= sec <= INT32_MAX:
        raise ValueError(f'stamp_ns: {stamp_ns!r} is outside builtin_interfaces/Time (int32 '
                         'seconds)')
    return sec, nanosec


class _Encoder:
    """A preallocated message whose stamp and float64 arrays are overwritten in place."""

    def __init__(self, writer: _Writer, stamp_offset: int | None) -> None:
        self.buffer = writer.buffer
        self._stamp_offset = stamp_offset

    def _view(self, offset: int, count: int) -> Array:
        return np.frombuffer(self.buffer, dtype='<f8', count=count, offset=offset)

    def _set_stamp(self, stamp_ns: int) -> None:
        assert self._stamp_offset is not None
        _STAMP.pack_into(self.buffer, self._stamp_offset, *_stamp_parts(stamp_ns))


def _header(writer: _Writer) -> int:
    """std_msgs/Header with an empty frame_id; returns the stamp's offset."""
    stamp = writer.uint32(0)
    writer.uint32(0)
    writer.string('')
    return stamp


class EffortCommandEncoder(_Encoder):
    """Publish-ready bytes of the command for ``joints``: a JointState with ``name`` and
    ``effort`` (position, velocity empty) and the state's stamp, or a Float64MultiArray
    (``command_type`` ``float64_multi_array``, no stamp). ``encode`` returns new bytes;
    the buffer behind them is reused."""

    def __init__(self, joints: Sequence[str], command_type: str = 'joint_state') -> None:
        writer = _Writer()
        self.n = len(joints)
        self.command_type = command_type
        if command_type == 'joint_state':
            stamp = _header(writer)
            writer.uint32(len(joints))
            for name in joints:
                writer.string(name)
            writer.float64_sequence(0)
            writer.float64_sequence(0)
            effort = writer.float64_sequence(self.n)
        elif command_type == 'float64_multi_array':
            stamp = None
            writer.uint32(0)              # layout.dim: none
            writer.uint32(0)              # layout.data_offset
            effort = writer.float64_sequence(self.n)
        else:
            raise ValueError(f'command_type: {command_type!r} must be joint_state or '
                             'float64_multi_array')
        super().__init__(writer, stamp)
        self._effort = self._view(effort, self.n)

    def encode(self, stamp_ns: int, effort: Array | Sequence[float]) -> bytes:
        """The message with ``effort`` (n values, joint order) at ``stamp_ns``."""
        if self._stamp_offset is not None:
            self._set_stamp(stamp_ns)
        self._effort[:] = effort
        return bytes(self.buffer)


class JointStateEncoder(_Encoder):
    """Publish-ready joint_states bytes (plant side): ``name``, ``position``, ``velocity``
    (``with_velocity`` False: empty, a plant without a velocity sensor), ``effort``."""

    def __init__(self, joints: Sequence[str], with_velocity: bool = True) -> None:
        writer = _Writer()
        self.n = n = len(joints)
        stamp = _header(writer)
        writer.uint32(n)
        for name in joints:
            writer.string(name)
        position = writer.float64_sequence(n)
        velocity = writer.float64_sequence(n if with_velocity else 0)
        effort = writer.float64_sequence(n)
        super().__init__(writer, stamp)
        self._position = self._view(position, n)
        self._velocity = self._view(velocity, n) if with_velocity else None
        self._effort = self._view(effort, n)

    def encode(self, stamp_ns: int, position: Array | Sequence[float],
               velocity: Array | Sequence[float] | None,
               effort: Array | Sequence[float]) -> bytes:
        self._set_stamp(stamp_ns)
        self._position[:] = position
        if self._velocity is not None:
            if velocity is None:
                raise ValueError('velocity: None, but this encoder was built with_velocity')
            self._velocity[:] = velocity
        self._effort[:] = effort
        return bytes(self.buffer)


_CLOCK = struct.Struct('<4siI')


def encode_clock(stamp_ns: int) -> bytes:
    """``rosgraph_msgs/Clock`` bytes for ``stamp_ns``."""
    return _CLOCK.pack(CDR_LE + b'\x00\x00', *_stamp_parts(stamp_ns))


class TimeReferenceEncoder(_Encoder):
    """Publish-ready ``sensor_msgs/TimeReference`` bytes: ``header.stamp``, ``time_ref`` and
    a fixed ``source`` (the plant's record of when each command took effect,
    :mod:`tdc_plant_sim.plant_node`)."""

    def __init__(self, source: str) -> None:
        writer = _Writer()
        stamp = _header(writer)
        self._time_ref_offset = writer.uint32(0)
        writer.uint32(0)
        writer.string(source)
        super().__init__(writer, stamp)

    def encode(self, stamp_ns: int, time_ref_ns: int) -> bytes:
        self._set_stamp(stamp_ns)
        _STAMP.pack_into(self.buffer, self._time_ref_offset, *_stamp_parts(time_ref_ns))
        return bytes(self.buffer)


class Float64MultiArrayEncoder(_Encoder):
    """Publish-ready ``std_msgs/Float64MultiArray`` bytes with a fixed layout (``dims``:
    (label, size, stride) per dimension, ``data_offset``) and ``count`` values, written in
    place (the controller's ``~/controller_state``, :mod:`tdc_control.state_layout`)."""

    def __init__(self, dims: Sequence[tuple[str, int, int]], count: int,
                 data_offset: int = 0) -> None:
        writer = _Writer()
        writer.uint32(len(dims))
        for label, size, stride in dims:
            writer.string(label)
            writer.uint32(size)
            writer.uint32(stride)
        writer.uint32(data_offset)
        data = writer.float64_sequence(count)
        super().__init__(writer, None)
        self.count = count
        self._data = self._view(data, count)

    def encode(self, values: Array | Sequence[float]) -> bytes:
        """The message with ``values`` (``count`` of them) as ``data``."""
        self._data[:] = values
        return bytes(self.buffer)
