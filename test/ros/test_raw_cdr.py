"""The raw CDR codec (tdc_control.ros.raw_cdr) against rclpy's and rosbags' (de)serialisation.

Seeded generators, no DDS: 10,000 JointState messages of random names, orders, lengths,
empty arrays, NaN, ±inf, huge and subnormal values, frame ids of every length modulo 8
(which moves every later field's alignment) and stamps; every malformed variant of a sample
of them (truncated at every byte, every length field lying, alignment padding missing) is
rejected and counted. Command and state bytes deserialise to exactly the message the
ordinary (message-object) path builds.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState, TimeReference
from std_msgs.msg import Float64MultiArray

from tdc_control.bag.cdr import typestore
from tdc_control.ros.raw_cdr.decode import (
    EffortCommandDecoder,
    JointSample,
    JointStateDecoder,
    parse_float64_multi_array,
    parse_joint_state,
    peek_stamp_ns,
)
from tdc_control.ros.raw_cdr.encode import (
    EffortCommandEncoder,
    Float64MultiArrayEncoder,
    JointStateEncoder,
    TimeReferenceEncoder,
    encode_clock,
)
from tdc_control.ros.raw_cdr.wire import CdrError

JOINT_STATE = 'sensor_msgs/msg/JointState'
SPECIAL = [0.0, -0.0, 1.0, -1.0, 1e308, -1e308, 5e-324, -5e-324, 2.2250738585072014e-308,
           math.pi, float('nan'), float('inf'), float('-inf')]
ALPHABET = list('abcdefghijklmnopqrstuvwxyz_0123456789') + ['é', 'ß', '軸', '/']


def random_name(rng: np.random.Generator) -> str:
    return ''.join(rng.choice(ALPHABET, int(rng.integers(1, 12))))


def random_values(rng: np.random.Generator, count: int) -> list[float]:
    kind = rng.integers(4)
    if kind == 0:
        return rng.normal(0.0, 10.0 ** float(rng.integers(-300, 300)), count).tolist()
    if kind == 1:
        return [SPECIAL[int(i)] for i in rng.integers(len(SPECIAL), size=count)]
    if kind == 2:          # arbitrary bit patterns: every double, NaN payloads included
        return np.frombuffer(rng.bytes(8 * count), dtype='<f8').tolist()
    return rng.uniform(-4.0, 4.0, count).tolist()


def random_joint_state(rng: np.random.Generator) -> JointState:
    count = int(rng.integers(0, 9))
    names = list(dict.fromkeys(random_name(rng) for _ in range(count)))
    if count > 1 and rng.random() < 0.05:
        names.append(names[0])                           # duplicate names
    n = len(names)
    msg = JointState(name=names)
    msg.header.frame_id = ''.join(rng.choice(ALPHABET, int(rng.integers(0, 10))))
    msg.header.stamp.sec = int(rng.integers(-(1 << 31), 1 << 31))
    msg.header.stamp.nanosec = int(rng.integers(0, 1 << 32))
    lengths = [n if rng.random() < 0.7 else int(rng.integers(0, 9)) for _ in range(3)]
    msg.position, msg.velocity, msg.effort = (random_values(rng, k) for k in lengths)
    return msg


def same_floats(ours: np.ndarray, theirs: object) -> bool:
    """Bit-for-bit equality (NaN payloads and the sign of zero included)."""
    return np.asarray(theirs, dtype='<f8').tobytes() == np.asarray(ours, dtype='<f8').tobytes()


def expected_sample(msg: JointState, joints: tuple[str, ...]) -> JointSample | str:
    """The controller's acceptance rules, from the message object (the ordinary path)."""
    names = list(msg.name)
    if len(set(names)) != len(names):
        return 'duplicate_names'
    if any(j not in names for j in joints):
        return 'missing_joint'
    count = len(names)
    if len(msg.position) != count or len(msg.velocity) not in (0, count) or len(
            msg.effort) not in (0, count):
        return 'length_mismatch'
    index = [names.index(j) for j in joints]
    position = np.asarray(msg.position, dtype=float)[index]
    velocity = np.asarray(msg.velocity, dtype=float)[index] if len(msg.velocity) else None
    effort = np.asarray(msg.effort, dtype=float)[index] if len(msg.effort) else None
    if not all(np.isfinite(v).all() for v in (position, velocity, effort) if v is not None):
        return 'non_finite'
    return JointSample(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, position,
                       velocity, effort)


def assert_same_sample(ours: JointSample | str, expected: JointSample | str) -> None:
    if isinstance(expected, str):
        assert ours == expected
        return
    assert isinstance(ours, JointSample), ours
    assert ours.stamp_ns == expected.stamp_ns
    assert same_floats(ours.position, expected.position)
    for mine, theirs in ((ours.velocity, expected.velocity), (ours.effort, expected.effort)):
        assert (mine is None) == (theirs is None)
        if mine is not None:
            assert same_floats(mine, theirs)


def rosbags_bytes(msg: JointState, little_endian: bool = False) -> bytes:
    """The message serialised by rosbags (padding zeroed, nothing after the message)."""
    store = typestore(JOINT_STATE)
    ros = store.types[JOINT_STATE]
    header = store.types['std_msgs/msg/Header']
    stamp = store.types['builtin_interfaces/msg/Time']
    value = ros(header(stamp(msg.header.stamp.sec, msg.header.stamp.nanosec),
                       msg.header.frame_id), list(msg.name),
                np.array(msg.position, dtype=float), np.array(msg.velocity, dtype=float),
                np.array(msg.effort, dtype=float))
    return bytes(store.serialize_cdr(value, JOINT_STATE, little_endian=little_endian))


def test_parse_agrees_with_rclpy_on_10000_generated_joint_states():
    rng = np.random.default_rng(12)
    decoders = {}
    checked = accepted = big = 0
    for _ in range(10_000):
        msg = random_joint_state(rng)
        data = serialize_message(msg)
        big_endian_data = rng.random() < 0.1
        if big_endian_data:
            data, big = rosbags_bytes(msg), big + 1
        theirs = deserialize_message(data, JointState)
        fields = parse_joint_state(data, from_serialize_message=True)
        assert fields.names == tuple(theirs.name)
        assert fields.frame_id == theirs.header.frame_id
        assert (fields.sec, fields.nanosec) == (theirs.header.stamp.sec,
                                                theirs.header.stamp.nanosec)
        for ours, field in ((fields.position, theirs.position),
                            (fields.velocity, theirs.velocity), (fields.effort, theirs.effort)):
            assert same_floats(ours, field)
        # The decoder for a controller of a random subset of the names, in a random order
        # (sometimes a joint the message does not have); decoded twice: learnt, then cached.
        names = list(msg.name)
        pick = list(rng.permutation(names)[:int(rng.integers(1, len(names) + 1))]
                    ) if names else []
        if not pick or rng.random() < 0.05:
            pick.append('absent_joint')
        joints = tuple(dict.fromkeys(str(p) for p in pick))
        decoder = decoders.setdefault(joints, JointStateDecoder(joints, True))
        expected = expected_sample(theirs, joints)
        for _ in range(2):
            assert_same_sample(decoder.decode(data), expected)
        # As DDS would deliver it (no slack after the message): the strict decoder agrees.
        if not big_endian_data:
            exact = data[:message_end(data)]
            assert_same_sample(JointStateDecoder(joints).decode(exact), expected)
        accepted += not isinstance(expected, str)
        checked += 1
    assert checked == 10_000 and big > 500
    assert accepted > 2_000           # the generator exercises the accepting path too


def test_cached_layout_reads_each_message_not_the_first():
    joints = ('b', 'a')
    decoder = JointStateDecoder(joints, from_serialize_message=True)
    rng = np.random.default_rng(1)
    for k in range(200):
        msg = JointState(name=['a', 'b', 'c'], position=rng.normal(size=3).tolist(),
                         velocity=rng.normal(size=3).tolist(), effort=[])
        msg.header.stamp.sec, msg.header.stamp.nanosec = k, 1000 * k
        sample = decoder.decode(serialize_message(msg))
        assert_same_sample(sample, expected_sample(msg, joints))
        assert sample.effort is None              # type: ignore[union-attr]
    assert decoder.cache.misses == 1 and decoder.cache.hits == 199
    # Same name bytes, other counts (effort now given): a new layout, not a wrong read.
    msg.effort = [1.0, 2.0, 3.0]
    assert_same_sample(decoder.decode(serialize_message(msg)), expected_sample(msg, joints))
    assert decoder.cache.misses == 2


def length_fields(data: bytes) -> list[tuple[int, str]]:
    """(offset, what) of every uint32 length/count of a little-endian JointState (walked
    here independently of the module under test)."""
    fields = []
    offset = 12

    def u32() -> int:
        nonlocal offset
        offset += -(offset - 4) % 4
        value = struct.unpack_from('<I', data, offset)[0]
        offset += 4
        return value
    fields.append((offset, 'frame_id'))
    length = u32()
    offset += length
    offset += -(offset - 4) % 4
    fields.append((offset, 'name count'))
    for i in range(u32()):
        offset += -(offset - 4) % 4
        fields.append((offset, f'name[{i}]'))
        length = u32()
        offset += length
    for what in ('position', 'velocity', 'effort'):
        offset += -(offset - 4) % 4
        fields.append((offset, what))
        count = u32()
        if count:
            offset += -(offset - 4) % 8
        offset += 8 * count
    return fields


def message_end(data: bytes) -> int:
    fields = length_fields(data)
    offset, _ = fields[-1]
    count = struct.unpack_from('<I', data, offset)[0]
    return offset + 4 + (-(offset) % 8 if count else 0) + 8 * count


def without_alignment(msg: JointState) -> bytes:
    """The message serialised with no padding at all (a producer that does not align)."""
    out = bytearray(b'\x00\x01\x00\x00')
    out += struct.pack('<iI', msg.header.stamp.sec, msg.header.stamp.nanosec)

    def string(text: str) -> None:
        raw = text.encode() + b'\x00'
        out.extend(struct.pack('<I', len(raw)) + raw)
    string(msg.header.frame_id)
    out += struct.pack('<I', len(msg.name))
    for name in msg.name:
        string(name)
    for values in (msg.position, msg.velocity, msg.effort):
        out += struct.pack(f'<I{len(values)}d', len(values), *values)
    return bytes(out)


def valid_messages(count: int, seed: int) -> list[JointState]:
    rng = np.random.default_rng(seed)
    messages = []
    while len(messages) < count:
        n = int(rng.integers(1, 7))
        names = [f'{random_name(rng)}{i}' for i in range(n)]
        msg = JointState(name=names, position=rng.uniform(-3, 3, n).tolist(),
                         velocity=rng.uniform(-3, 3, n).tolist() if rng.random() < .7 else [],
                         effort=rng.uniform(-9, 9, n).tolist() if rng.random() < .7 else [])
        msg.header.frame_id = 'x' * int(rng.integers(0, 8))
        msg.header.stamp.sec = int(rng.integers(0, 1000))
        messages.append(msg)
    return messages


def test_malformed_buffers_are_rejected_and_counted_never_accepted():
    rng = np.random.default_rng(7)
    cases = 0
    for msg in valid_messages(60, 3):
        joints = tuple(msg.name)
        decoder = JointStateDecoder(joints)
        # As DDS delivers it: the message's bytes and nothing after them (serialize_message's
        # slack bytes could hold a valid tail, and a lie could then read as another message).
        data = serialize_message(msg)
        end = message_end(data)
        data = data[:end]
        assert isinstance(decoder.decode(data), JointSample)    # learnt: a cached layout
        bad = [data[:cut] for cut in range(end)]                 # truncated at every byte
        for offset, _ in length_fields(data):                    # every length lying
            value = struct.unpack_from('<I', data, offset)[0]
            for lie in {value + 1, value + 2, value + 8, max(value - 1, 0) if value else 1,
                        0 if value else 3, 0xFFFFFFFF, 0x7FFFFFFF, int(rng.integers(9, 1 << 32))}:
                if lie != value:
                    mutated = bytearray(data)
                    struct.pack_into('<I', mutated, offset, lie)
                    bad.append(bytes(mutated))
        packed = without_alignment(msg)
        if packed != data[:len(packed)]:
            bad.append(packed)
        bad.append(data[:end] + bytes(16))                       # more than padding after it
        bad.append(b'\x00\x02' + data[2:])                       # PL_CDR: not this encoding
        for buffer in bad:
            before = sum(decoder.rejected.values())
            result = decoder.decode(buffer)
            assert isinstance(result, str), (msg, buffer.hex())
            assert sum(decoder.rejected.values()) == before + 1
            with pytest.raises(CdrError):
                if result in ('malformed', 'unsupported_encoding'):
                    parse_joint_state(buffer)
                else:                 # well formed but inconsistent: still never accepted
                    raise CdrError(result, 'semantic')
            cases += 1
        assert isinstance(decoder.decode(data), JointSample)    # and it still decodes
    assert cases > 5_000


def test_odd_alignment_of_the_buffer_in_memory():
    msg = valid_messages(1, 5)[0]
    data = serialize_message(msg)
    shifted = memoryview(b'\x00' + data)[1:]                     # starts at an odd address
    decoder = JointStateDecoder(tuple(msg.name), from_serialize_message=True)
    for _ in range(2):
        assert_same_sample(decoder.decode(shifted), expected_sample(msg, tuple(msg.name)))


def test_command_bytes_deserialise_to_the_ordinary_message():
    rng = np.random.default_rng(3)
    store = typestore(JOINT_STATE, 'std_msgs/msg/Float64MultiArray')
    for n in (1, 2, 6, 7):
        joints = [f'joint{i + 1}' for i in range(n)]
        encoder = EffortCommandEncoder(joints)
        array_encoder = EffortCommandEncoder(joints, 'float64_multi_array')
        for _ in range(50):
            effort = random_values(rng, n)
            stamp_ns = int(rng.integers(0, (1 << 31) * 10**9))
            # The ordinary path: one JointState refilled per tick.
            ordinary = JointState(name=joints, effort=effort)
            ordinary.header.stamp.sec, ordinary.header.stamp.nanosec = divmod(stamp_ns, 10**9)
            data = encoder.encode(stamp_ns, np.array(effort))
            theirs = deserialize_message(data, JointState)
            assert theirs.header == ordinary.header and list(theirs.name) == joints
            assert len(theirs.position) == 0 and len(theirs.velocity) == 0
            assert same_floats(np.array(effort), theirs.effort)
            assert data == rosbags_bytes(ordinary, little_endian=True)      # byte for byte
            bag = store.deserialize_cdr(data, JOINT_STATE)
            assert list(bag.name) == joints and same_floats(bag.effort, effort)
            assert (bag.header.stamp.sec, bag.header.stamp.nanosec) == divmod(stamp_ns, 10**9)
            data = array_encoder.encode(stamp_ns, effort)
            theirs = deserialize_message(data, Float64MultiArray)
            assert theirs == Float64MultiArray(data=effort) or same_floats(
                np.array(effort), theirs.data)
            assert len(theirs.layout.dim) == 0 and theirs.layout.data_offset == 0
            assert same_floats(store.deserialize_cdr(
                data, 'std_msgs/msg/Float64MultiArray').data, effort)


def test_controller_state_bytes_deserialise_to_the_ordinary_message():
    from std_msgs.msg import MultiArrayDimension, MultiArrayLayout

    from tdc_control.loop import state_layout
    rng = np.random.default_rng(5)
    for n in (1, 2, 6, 7):
        layout = state_layout.layout_for([f'joint{i + 1}' for i in range(n)])
        dims = [(layout.field_label, layout.n_fields, layout.n_fields * n),
                (layout.joint_label, n, n)]
        encoder = Float64MultiArrayEncoder(dims, layout.n_fields * n)
        for _ in range(20):
            values = random_values(rng, layout.n_fields * n)
            # the ordinary path: the message object with its layout, data filled per tick
            ordinary = Float64MultiArray(layout=MultiArrayLayout(dim=[
                MultiArrayDimension(label=label, size=size, stride=stride)
                for label, size, stride in dims], data_offset=0), data=values)
            data = encoder.encode(np.array(values))
            theirs = deserialize_message(data, Float64MultiArray)
            assert theirs.layout == ordinary.layout
            assert same_floats(np.array(values), theirs.data)
            assert len(data) == len(serialize_message(ordinary))


def test_plant_side_state_and_clock_bytes():
    rng = np.random.default_rng(4)
    store = typestore(JOINT_STATE, 'rosgraph_msgs/msg/Clock')
    for n, with_velocity in ((1, True), (6, True), (3, False)):
        joints = [f'j{i}' for i in range(n)]
        encoder = JointStateEncoder(joints, with_velocity)
        for _ in range(20):
            position, velocity, effort = (rng.normal(size=n) for _ in range(3))
            stamp_ns = int(rng.integers(0, 1 << 50))
            data = encoder.encode(stamp_ns, position, velocity if with_velocity else None,
                                  effort)
            ordinary = JointState(name=joints, position=position.tolist(),
                                  velocity=velocity.tolist() if with_velocity else [],
                                  effort=effort.tolist())
            ordinary.header.stamp.sec, ordinary.header.stamp.nanosec = divmod(stamp_ns, 10**9)
            assert deserialize_message(data, JointState) == ordinary
            assert store.deserialize_cdr(data, JOINT_STATE).name == joints
            # and the controller's decoder reads it back exactly
            sample = JointStateDecoder(joints[::-1]).decode(data)   # exact: no slack
            assert isinstance(sample, JointSample) and sample.stamp_ns == stamp_ns
            assert same_floats(sample.position, position[::-1])
    clock = encode_clock(1_234_567_890_123)
    assert deserialize_message(clock, Clock) == Clock(clock=Time(sec=1234, nanosec=567890123))
    assert store.deserialize_cdr(clock, 'rosgraph_msgs/msg/Clock').clock.sec == 1234
    with pytest.raises(ValueError, match='stamp_ns'):
        encode_clock(1 << 80)


def test_applied_command_bytes():
    """The plant's record of when a command took effect (sensor_msgs/TimeReference): rclpy
    and rosbags read back exactly the stamps written, for every length of ``source`` modulo
    4 (which moves nothing before it, but pads the end)."""
    rng = np.random.default_rng(5)
    store = typestore('sensor_msgs/msg/TimeReference')
    for source in ('', 'a', 'ab', 'abc', 'effort_commands'):
        encoder = TimeReferenceEncoder(source)
        for _ in range(20):
            stamp_ns, time_ref_ns = (int(v) for v in rng.integers(0, 1 << 50, size=2))
            data = encoder.encode(stamp_ns, time_ref_ns)
            ordinary = TimeReference(source=source)
            ordinary.header.stamp.sec, ordinary.header.stamp.nanosec = divmod(stamp_ns, 10**9)
            ordinary.time_ref.sec, ordinary.time_ref.nanosec = divmod(time_ref_ns, 10**9)
            assert deserialize_message(data, TimeReference) == ordinary
            theirs = store.deserialize_cdr(data, 'sensor_msgs/msg/TimeReference')
            assert (theirs.time_ref.sec, theirs.time_ref.nanosec) == divmod(time_ref_ns, 10**9)
    with pytest.raises(ValueError, match='stamp_ns'):
        TimeReferenceEncoder('x').encode(0, 1 << 80)


def test_plant_side_command_decoding():
    joints = ('a', 'b', 'c')
    decoder = EffortCommandDecoder(joints, from_serialize_message=True)
    cases = [
        (JointState(name=['c', 'a', 'b'], effort=[3.0, 1.0, 2.0]), [1.0, 2.0, 3.0]),
        (JointState(name=['c', 'a', 'b'], effort=[6.0, 4.0, 5.0]), [4.0, 5.0, 6.0]),  # cached
        (JointState(name=['a', 'b'], effort=[1.0, 2.0]), 'missing_joint'),
        (JointState(name=['a', 'b', 'x'], effort=[1.0, 2.0, 3.0]), 'unknown_joint'),
        (JointState(name=['a', 'a', 'b'], effort=[1.0, 2.0, 3.0]), 'duplicate_names'),
        (JointState(name=['a', 'b', 'c'], effort=[1.0, 2.0]), 'length_mismatch'),
        (JointState(name=['c', 'a', 'b'], effort=[1.0, float('nan'), 2.0]), 'non_finite'),
    ]
    for msg, expected in cases:
        result = decoder.decode(serialize_message(msg))
        if isinstance(expected, str):
            assert result == expected
        else:
            assert isinstance(result, np.ndarray) and result.tolist() == expected
    assert sum(decoder.rejected.values()) == 5
    assert decoder.decode(b'\x00\x01\x00') == 'malformed'
    arrays = EffortCommandDecoder(joints, 'float64_multi_array', from_serialize_message=True)
    assert arrays.decode(serialize_message(Float64MultiArray(data=[1.0, 2.0, 3.0]))
                         ).tolist() == [1.0, 2.0, 3.0]       # type: ignore[union-attr]
    assert arrays.decode(serialize_message(Float64MultiArray(data=[1.0]))) == 'length_mismatch'
    assert arrays.decode(serialize_message(Float64MultiArray(data=[1.0, math.inf, 0.0]))
                         ) == 'non_finite'
    data = serialize_message(Float64MultiArray(data=[1.0, 2.0, 3.0]))
    for cut in range(len(data)):
        assert arrays.decode(data[:cut]) == 'malformed'
    assert parse_float64_multi_array(data).tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(CdrError, match='after the message'):
        parse_float64_multi_array(serialize_message(Float64MultiArray(data=[])))
    with pytest.raises(ValueError, match='command_type'):
        EffortCommandDecoder(joints, 'twist')


def test_peek_stamp_reads_the_header_of_any_bytes_long_enough():
    msg = JointState(name=['a'], position=[float('nan')])
    msg.header.stamp = Time(sec=12, nanosec=345)
    data = serialize_message(msg)
    assert peek_stamp_ns(data) == 12 * 10**9 + 345
    assert peek_stamp_ns(data[:11]) is None
    assert peek_stamp_ns(b'\x00\x00' + data[2:]) is None        # big endian: not ours
