"""Encoding the tick path's messages into raw CDR: effort commands, joint states, the clock
and applied-command records, into preallocated buffers.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from tdc_control.ros.raw_cdr.wire import (
    _STAMP,
    CDR_LE,
    HEADER_SIZE,
    INT32_MAX,
    INT32_MIN,
    NS_PER_S,
)

Array = np.ndarray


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
