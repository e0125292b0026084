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
  ``~/law_state``) and :func:`encode_clock` (``rosgraph_msgs/Clock``).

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

