"""``joint_states`` as the controller takes it: serialized bytes → the loop's
:class:`~tdc_control.loop.envelope.Sample` in the ``joints`` order, or
:class:`~tdc_control.loop.envelope.Rejected` with the decoder's reason.

Raw CDR (:mod:`tdc_control.ros.raw_cdr`): decoded from the serialized bytes straight into the
joint order (a layout cached per name list), no message object per tick.
"""

from __future__ import annotations

from collections.abc import Sequence

from tdc_control.loop.envelope import Rejected, Sample
from tdc_control.ros.raw_cdr.decode import JointStateDecoder, peek_stamp_ns

# The stamp a rejected sample whose bytes carry none is counted under: equal to no state's
# (so it is never answered as a repeat of the last one).
NO_STAMP = -(1 << 63)


class JointStateSamples:
    """The samples of ``joints`` in serialized joint_states messages (:meth:`read`)."""

    def __init__(self, joints: Sequence[str]) -> None:
        # serialize_message's slack accepted too: what ros2 bag play publishes from a bag
        # that a rosbag2_py script wrote with it (as rclpy's deserialiser accepts it)
        # NaN passes the decoder: the loop rejects it only in a field its law reads
        self._decoder = JointStateDecoder(joints, from_serialize_message=True,
                                          finite_only=False)

    def read(self, data: bytes) -> Sample | Rejected:
        """The serialized message in ``joints`` order, or the reason it is rejected (the
        decoder's: missing_joint, duplicate_names, length_mismatch, non_finite, malformed,
        unsupported_encoding), under its stamp where the bytes have one."""
        decoded = self._decoder.decode(data)
        if isinstance(decoded, str):
            stamp_ns = peek_stamp_ns(data)
            return Rejected(NO_STAMP if stamp_ns is None else stamp_ns, decoded)
        return Sample(*decoded)
