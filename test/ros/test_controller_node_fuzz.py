"""tdc_controller over DDS under a fixed-seed fuzz of a few thousand hostile
joint_states (test/support/fuzz.py), then a good sample, then a rejected-only stream.

Asserted: no non-finite or over-limit command is ever published; every message the node
took is counted in /diagnostics under exactly one outcome, and the rejections are exactly
those an independent oracle expects (fewer only by messages DDS lost on the way, which the
node's own ``samples`` counter shows); consecutive answers to one stamp are identical; the
node answers a good sample afterwards; a rejected-only stream faults within state_timeout.
The longer run is ``bench/fuzz_controller.py``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sensor_msgs.msg import JointState
from support.fuzz import PERIOD_NS, diagnostics_after, problems, publish_fuzz
from support.ros import CONFIG, Client, Processes, joint_state, stamp_ns, values

pytestmark = pytest.mark.ros

JOINTS = ('a', 'b')
EFFORT_LIMIT = 20.0
STATE_TIMEOUT_S = 0.3
SEED, COUNT = 16, 3000
PACE_S = 2.5e-3             # between messages (s)
# The input thread SCHED_FIFO, as on a real-time host: the oracle is judged on what the node
# took, and on a busy 2-core host a default-priority node lost 10–27 % of a 400 Hz stream
# (3–5 % at priority 50).
PARAMS = {'joints': list(JOINTS), 'max_stamp_gap': 0.05, 'state_timeout': STATE_TIMEOUT_S,
          'effort_limit': [EFFORT_LIMIT], 'thread_priority': 50}


@pytest.fixture()
def controller(ros_env: dict[str, str], tmp_path: Path) -> Iterator[tuple[Client, Processes]]:
    procs = Processes(ros_env, tmp_path)
    client = Client(ros_env, record=('commands',))
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'], PARAMS)
        assert client.spin_until(lambda: client.command_sub.get_publisher_count() > 0
                                 and client.node.count_subscribers('joint_states') > 0,
                                 30.0), procs.log('controller')
        yield client, procs
    finally:
        client.close()
        procs.kill_all()


def test_fuzz_never_publishes_an_unsafe_command_and_counts_every_rejection(
        controller: tuple[Client, Processes]) -> None:
    client, procs = controller
    publisher = client.publisher('joint_states', JointState)
    sent = publish_fuzz(publisher, SEED, COUNT, JOINTS, 100 * 1_000_000_000, PACE_S,
                        int(PARAMS['max_stamp_gap'] * 1e9))
    assert sum(sent.expected.values()) > 600 and len(sent.expected) == 6, sent.expected
    client.spin_for(0.5)
    diag = diagnostics_after(client, time.monotonic())
    lost = COUNT - int(diag['samples'])
    assert lost < COUNT // 10, (diag['samples'], procs.log('controller')[-2000:])
    assert problems(diag, sent, client.commands, EFFORT_LIMIT) == []
    # Repeats were exercised: the fuzz sends them (a fixed seed), and the node answered
    # them as repeats, less those a lost original turned into ticks (a loaded host loses
    # more: 50 of 75 counted in one run)
    assert int(diag['ticks']) > 1000 and sent.repeats > 50
    assert int(diag['repeated_states']) > sent.repeats // 2, (diag, sent.repeats)
    assert 'Traceback' not in procs.log('controller')
    print(f'fuzz: {COUNT} sent, {diag["samples"]} taken, {diag["rejected_samples"]} rejected '
          f'{sent.expected}, {len(client.commands)} commands checked')

    # a good sample afterwards is answered, finite and within the limit
    good_stamp = sent.last_stamp_ns + PERIOD_NS
    seen = len(client.commands)
    publisher.publish(joint_state(JOINTS, [0.1, -0.1], [0.0, 0.0], [0.0, 0.0], good_stamp))
    assert client.spin_until(lambda: any(stamp_ns(c) == good_stamp
                                         for c in client.commands[seen:]), 5.0)
    answered_at = time.monotonic()
    # then nothing but rejected samples: no command, the fault within state_timeout
    seen = len(client.commands)
    for k in range(200):
        publisher.publish(joint_state(JOINTS, [math.nan, 0.0], [0.0, 0.0], [0.0, 0.0],
                                      good_stamp + (k + 1) * PERIOD_NS))
        client.spin_for(0.005)
    faults = [(stamp, values(status)) for stamp, array in client.diagnostics
              if stamp > answered_at for status in array.status
              if 'tdc_controller' in status.name and values(status).get('state') == 'fault'
              and 'no valid joint_states' in values(status).get('last_fault', '')]
    assert faults, client.diagnostics[-1]
    # fault at state_timeout, reported at once by the watchdog (period ≤ 50 ms); the rest
    # of the bound is this loaded host's scheduling, not the node's rule
    assert faults[0][0] - answered_at < STATE_TIMEOUT_S + 0.5
    assert int(faults[0][1]['fault.no_valid_samples']) >= 1
    assert len(client.commands) == seen


def test_a_resent_state_is_answered_under_the_lowered_effort_limit(
        controller: tuple[Client, Processes]) -> None:
    """Over DDS: 20 N·m stored, effort_limit set to 5, the same stamp
    re-sent: answered with 5 (the stored command re-saturated), not 20."""
    client, _ = controller
    publisher = client.publisher('joint_states', JointState)
    stamp = 7 * 1_000_000_000

    def answer(k: int, position: float) -> list[float]:
        seen = len(client.commands)
        for _ in range(10):     # a message can be lost while the publisher is being matched
            publisher.publish(joint_state(JOINTS, [position, position], [0.0, 0.0],
                                          [0.0, 0.0], stamp + k * PERIOD_NS))
            if client.spin_until(lambda: any(stamp_ns(c) == stamp + k * PERIOD_NS
                                             for c in client.commands[seen:]), 0.5):
                break
        return [list(c.effort) for c in client.commands[seen:]
                if stamp_ns(c) == stamp + k * PERIOD_NS][0]
    answer(0, 0.0)
    far = answer(1, -3.0)                          # far below θ_d: saturated
    assert [abs(v) for v in far] == [EFFORT_LIMIT, EFFORT_LIMIT]
    results = client.set_parameters({'effort_limit': [5.0]})
    assert all(r.successful for r in results), [r.reason for r in results]
    client.spin_for(0.2)                           # the commit guard condition has fired
    again = answer(1, -3.0)
    assert again == [math.copysign(5.0, v) for v in far]
