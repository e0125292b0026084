"""Issue 16: tdc_controller over DDS under a fixed-seed fuzz of a few thousand hostile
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
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from support.fuzz import PERIOD_NS, fuzz_messages
from support.ros import CONFIG, Client, Processes, joint_state, stamp_ns, values

pytestmark = pytest.mark.ros

JOINTS = ('a', 'b')
EFFORT_LIMIT = 20.0
STATE_TIMEOUT_S = 0.3
SEED, COUNT = 16, 3000
PACE_S = 2.5e-3             # between messages (s)
PARAMS = {'joints': list(JOINTS), 'max_stamp_gap': 0.05, 'state_timeout': STATE_TIMEOUT_S,
          'effort_limit': [EFFORT_LIMIT]}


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


def diagnostics_after(client: Client, since: float, timeout: float = 5.0) -> dict[str, str]:
    """The controller's first /diagnostics published after wall time ``since``."""
    found: list[dict[str, str]] = []

    def done() -> bool:
        for stamp, array in client.diagnostics:
            for status in array.status:
                if stamp > since and 'tdc_controller' in status.name:
                    found.append(values(status))
                    return True
        return False
    assert client.spin_until(done, timeout), 'no /diagnostics'
    return found[0]


def counted(diag: Mapping[str, str], key: str) -> int:
    return int(diag.get(key, '0'))


def assert_every_command_safe(commands: list[JointState]) -> None:
    efforts = np.array([c.effort for c in commands], dtype=float)
    assert efforts.size and np.isfinite(efforts).all()
    assert np.abs(efforts).max() <= EFFORT_LIMIT
    for before, after in zip(commands, commands[1:]):       # a repeat: the same answer
        if stamp_ns(before) == stamp_ns(after):
            assert list(before.effort) == list(after.effort), stamp_ns(after)


def fuzz(client: Client, seed: int, count: int, base_ns: int) -> dict[str, Any]:
    """Publish the fuzz every PACE_S; what was sent and what the oracle expects."""
    publisher = client.publisher('joint_states', JointState)
    expected: dict[str, int] = {}
    last_stamp = base_ns
    started = time.monotonic()
    for k, item in enumerate(fuzz_messages(seed, count, JOINTS, base_ns)):
        publisher.publish(item.msg)
        if item.rejection:
            expected[item.rejection] = expected.get(item.rejection, 0) + 1
        last_stamp = max(last_stamp, stamp_ns(item.msg))
        # paced so the node's depth-1 input is not overwritten (on a loaded host a few
        # may be; the node's samples counter says how many it took)
        while time.monotonic() < started + (k + 1) * PACE_S:
            pass
    return {'expected': expected, 'last_stamp': last_stamp}


def test_fuzz_never_publishes_an_unsafe_command_and_counts_every_rejection(
        controller: tuple[Client, Processes]) -> None:
    client, procs = controller
    base = 100 * 1_000_000_000
    sent = fuzz(client, SEED, COUNT, base)
    expected = sent['expected']
    assert sum(expected.values()) > 600 and len(expected) == 5, expected   # all kinds tried
    client.spin_for(0.5)
    diag = diagnostics_after(client, time.monotonic())
    samples = counted(diag, 'samples')
    lost = COUNT - samples
    assert 0 <= lost < COUNT // 10, (samples, procs.log('controller')[-2000:])
    # every message the node took: exactly one counted outcome
    assert samples == (counted(diag, 'ticks') + counted(diag, 'repeated_states')
                       + counted(diag, 'rejected_samples') + counted(diag, 'tick_errors')
                       + counted(diag, 'fault.non_finite_effort')), diag
    for reason, count in expected.items():
        got = counted(diag, f'rejected.{reason}')
        assert count - lost <= got <= count, (reason, got, count, lost)
    assert counted(diag, 'rejected_samples') == sum(
        counted(diag, f'rejected.{r}') for r in expected)
    assert counted(diag, 'ticks') > 1000
    assert_every_command_safe(client.commands)
    assert 'Traceback' not in procs.log('controller')

    # a good sample afterwards is answered, finite and within the limit
    good_stamp = sent['last_stamp'] + PERIOD_NS
    publisher = client.publisher('joint_states', JointState)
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
    assert_every_command_safe(client.commands)
