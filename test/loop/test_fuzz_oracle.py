"""The fuzz oracle (test/support/fuzz.py, used over DDS by test/test_ros_fuzz.py) agrees with
the controller's decoder and loop in this process, message by message: the NaN rules by
field included."""

from __future__ import annotations

from rclpy.serialization import serialize_message
from support.fuzz import fuzz_messages
from support.loop_params import default_params

from tdc_control.loop.control_loop import ControlLoop, Outcome
from tdc_control.loop.envelope import Rejected, Sample
from tdc_control.ros.raw_cdr.decode import JointStateDecoder, peek_stamp_ns

JOINTS = ['joint1', 'joint2']


def test_every_rejection_is_the_one_the_oracle_expects():
    loop = ControlLoop(default_params(joints=JOINTS), 2, joint_names=JOINTS)
    decoder = JointStateDecoder(JOINTS, from_serialize_message=True, finite_only=False)
    gap_ns = loop.config.max_stamp_gap_ns
    mismatches, kinds = [], set()
    for i, message in enumerate(fuzz_messages(3, 3000, JOINTS, 10**9, gap_ns, hostile=0.1)):
        data = serialize_message(message.msg)
        decoded = decoder.decode(data)
        sample = (Rejected(peek_stamp_ns(data) or 0, decoded) if isinstance(decoded, str)
                  else Sample(*decoded))
        before = dict(loop.stats.rejected)
        result = loop.tick(sample)
        if result.outcome is Outcome.LAW_ERROR:
            continue                                   # counted apart, as over DDS
        # the reason counted (a rejected sample at the answered stamp is still answered)
        counted = [k for k, v in loop.stats.rejected.items() if v != before.get(k, 0)]
        got = counted[0] if counted else ''
        kinds.add(got)
        if got != message.rejection:
            mismatches.append((i, message.rejection, got))
    assert not mismatches, mismatches[:10]
    assert {'', 'non_finite', 'out_of_envelope', 'missing_joint'} <= kinds
