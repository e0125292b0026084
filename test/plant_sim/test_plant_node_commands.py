"""The plant node's raw command path over DDS: every bad command is rejected and counted by
reason, never applied, and the node keeps publishing finite states.

The plant takes ``effort_commands`` as serialized CDR and decodes it itself
(:class:`tdc_control.ros.raw_cdr.decode.EffortCommandDecoder`), so bytes that are not a well-formed
JointState (published here raw: truncated, a count that lies) must be refused as
``malformed`` just as rclpy would never have handed them over as a message.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from support.ros import CONFIG, Client, Processes, joint_state, values

from tdc_control.ros.raw_cdr.encode import EffortCommandEncoder

pytestmark = pytest.mark.ros

JOINT = 'joint1'
# a command the plant took is counted in its next diagnostics (1 Hz): well within this
RESEND_S = 5.0
SENDS = 6                   # 30 s in all


def _lying_count(data: bytes) -> bytes:
    """The JointState's name count (after the 4-byte header, the 8-byte stamp and the empty
    frame_id, its length, NUL and padding: offset 20) raised to 1000."""
    return data[:20] + struct.pack('<I', 1000) + data[24:]


def rejected_count(client: Client, reason: str) -> int:
    """The plant's count of commands rejected for ``reason``, from its last diagnostics."""
    status = client.latest_diagnostic('plant')
    return 0 if status is None else int(values(status).get(f'rejected.{reason}', 0))


def send_counted(client: Client, procs: Processes, publisher: Any, message: Any, reason: str
                 ) -> None:
    """Publish one bad command and wait until the plant has counted it: the plant keeps the
    newest command only (best effort, depth 1), so a command sent before the last one was
    taken would replace it, uncounted. Not counted within :data:`RESEND_S`, it was dropped
    (a best-effort reader that had not matched this writer yet) and is sent again."""
    before = rejected_count(client, reason)
    for _ in range(SENDS):
        publisher.publish(message)
        if client.spin_until(lambda: rejected_count(client, reason) > before, RESEND_S):
            return
    raise AssertionError((reason, before, procs.log('plant')))


def test_bad_commands_are_rejected_by_reason_and_never_applied(ros_env: dict[str, str],
                                                                tmp_path: Path) -> None:
    procs = Processes(ros_env, tmp_path)
    client = Client(ros_env, name='bad_commands', controller='/tdc_plant_sim',
                    record=('joint_states',))
    try:
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                    {'mode': 'realtime', 'duration': 0.0, 'wait_for_subscribers': 0})
        assert client.spin_until(lambda: len(client.joint_states) > 50, 60.0), \
            procs.log('plant')
        names = client.joint_states[-1].name
        assert list(names) == [JOINT], names
        # Exactly a message's bytes (serialize_message would leave slack after it).
        good = EffortCommandEncoder([JOINT]).encode(0, [1.0])
        bad = {
            'non_finite': joint_state([JOINT], [], effort=[float('nan')]),
            'unknown_joint': joint_state(['elbow'], [], effort=[1.0]),
            'length_mismatch': joint_state([JOINT], [], effort=[1.0, 2.0]),
            'duplicate_names': joint_state([JOINT, JOINT], [], effort=[1.0, 1.0]),
            'malformed': [good[:len(good) // 2], _lying_count(good)],
        }
        publisher = client.publisher('effort_commands', JointState)
        for reason, messages in bad.items():
            for message in (messages if isinstance(messages, list) else [messages] * 2):
                send_counted(client, procs, publisher, message, reason)

        def counted() -> dict[str, str] | None:
            status = client.latest_diagnostic('plant')
            return None if status is None else values(status)
        expected = {f'rejected.{reason}': '2' for reason in bad}
        assert client.spin_until(
            lambda: (counted() or {}).items() >= expected.items(), 30.0), (
                {k: v for k, v in (counted() or {}).items() if k.startswith('rejected')},
                procs.log('plant'))
        assert procs.procs['plant'].poll() is None, procs.log('plant')
        states = client.joint_states[-200:]
        assert all(np.isfinite(s.position).all() and np.isfinite(s.effort).all()
                   for s in states)
        # No bad command was applied: the brake still holds the arm (no command yet).
        assert {tuple(s.effort) for s in states} == {tuple(states[-1].effort)}
        assert states[-1].effort[0] != 1.0
        # and the good bytes the bad ones were made from are applied (the period's mean)
        count = len(client.joint_states)
        publisher.publish(good)
        assert client.spin_until(lambda: any(
            s.effort[0] == 1.0 for s in client.joint_states[count:]), 30.0), procs.log('plant')
        # and so is what a bag written through serialize_message plays (its slack bytes)
        count = len(client.joint_states)
        publisher.publish(serialize_message(joint_state([JOINT], [], effort=[2.0])))
        assert client.spin_until(lambda: any(
            s.effort[0] == 2.0 for s in client.joint_states[count:]), 30.0), procs.log('plant')
    finally:
        client.close()
        procs.kill_all()


def test_chain_refuses_a_wrong_length_command_and_keeps_the_last_good_one(
        ros_env: dict[str, str], tmp_path: Path) -> None:
    """``interface: ros2_control``: forward_command_controller's rule for a Float64MultiArray
    whose length is not the joints' count — refused, counted, logged; the command in effect
    stays the last good one."""
    procs = Processes(ros_env, tmp_path)
    client = Client(ros_env, name='chain_commands', controller='/tdc_plant_sim',
                    record=('joint_states',))
    try:
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                    {'mode': 'realtime', 'duration': 0.0, 'wait_for_subscribers': 0,
                     'interface': 'ros2_control',
                     # the drive's watchdog would brake once no good command came for this
                     # long; what is asserted is the command held before that
                     'command_timeout': 60.0})
        assert client.spin_until(lambda: len(client.joint_states) > 50, 60.0), \
            procs.log('plant')
        publisher = client.publisher('/effort_controller/commands', Float64MultiArray)

        def applied_after(count: int, effort: float) -> bool:
            return any(s.effort[0] == effort for s in client.joint_states[count:])
        count = len(client.joint_states)
        publisher.publish(Float64MultiArray(data=[1.0]))
        assert client.spin_until(lambda: applied_after(count, 1.0), 30.0), procs.log('plant')
        for wrong in ([5.0, 6.0], []):
            send_counted(client, procs, publisher, Float64MultiArray(data=wrong),
                         'length_mismatch')

        def counted() -> dict[str, str]:
            status = client.latest_diagnostic('plant')
            return {} if status is None else values(status)
        assert client.spin_until(lambda: counted().get('rejected.length_mismatch') == '2',
                                 30.0), (counted(), procs.log('plant'))
        count = len(client.joint_states)
        assert client.spin_until(lambda: len(client.joint_states) > count + 50, 30.0)
        assert {s.effort[0] for s in client.joint_states[count:]} == {1.0}   # the good one
        assert 'effort command rejected (length_mismatch)' in procs.log('plant')
        assert procs.procs['plant'].poll() is None, procs.log('plant')
    finally:
        client.close()
        procs.kill_all()
