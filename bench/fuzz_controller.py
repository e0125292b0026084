"""The long fuzz of tdc_controller over DDS (``make fuzz``; the short one is
test/test_ros_fuzz.py): several seeds on a 1-joint and a 6-joint controller, the messages of
test/support/fuzz.py, each run judged by the same rules (support.fuzz.problems): no
non-finite or over-limit command, every message the node took counted under one outcome,
the rejections those the oracle expects, one answer per repeated stamp; then a good sample
must be answered.

    python bench/fuzz_controller.py [--messages 10000] [--seeds 2] [--pace-ms 2.5]

Prints the counts tried and exits 1 on any problem.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EFFORT_LIMIT = 20.0
MAX_STAMP_GAP_NS = 50_000_000
JOINT_SETS = (('j1',), tuple(f'j{i}' for i in range(1, 7)))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--messages', type=int, default=10_000, help='per seed and joint set')
    parser.add_argument('--seeds', type=int, default=2)
    parser.add_argument('--pace-ms', type=float, default=2.5)
    args = parser.parse_args()
    sys.path[:0] = [str(REPO / 'src'), str(REPO / 'test')]
    from conftest import isolated_ros_env
    from sensor_msgs.msg import JointState
    from support.fuzz import PERIOD_NS, diagnostics_after, problems, publish_fuzz
    from support.ros import CONFIG, Client, Processes, joint_state, stamp_ns

    failures, totals = 0, {'sent': 0, 'taken': 0, 'rejected': 0, 'commands': 0}
    for joints in JOINT_SETS:
        with isolated_ros_env() as env, tempfile.TemporaryDirectory() as logs:
            procs = Processes(env, Path(logs))
            client = Client(env, record=('commands',))
            try:
                procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                            {'joints': list(joints), 'effort_limit': [EFFORT_LIMIT],
                             'state_timeout': 0.3,
                             'max_stamp_gap': MAX_STAMP_GAP_NS * 1e-9})
                if not client.spin_until(lambda: client.command_sub.get_publisher_count() > 0,
                                         30.0):
                    print(procs.log('controller'))
                    return 1
                publisher = client.publisher('joint_states', JointState)
                for seed in range(args.seeds):
                    base = (1000 + 100 * seed) * 1_000_000_000 * (args.messages // 1000 + 1)
                    del client.commands[:]
                    before = diagnostics_after(client, time.monotonic())
                    sent = publish_fuzz(publisher, seed, args.messages, joints, base,
                                        args.pace_ms * 1e-3, MAX_STAMP_GAP_NS)
                    client.spin_for(0.5)
                    after = diagnostics_after(client, time.monotonic())
                    found = problems(after, sent, client.commands, EFFORT_LIMIT, before)
                    taken = int(after['samples']) - int(before['samples'])
                    good = sent.last_stamp_ns + PERIOD_NS
                    seen = len(client.commands)
                    publisher.publish(joint_state(joints, [0.0] * len(joints),
                                                  [0.0] * len(joints), [0.0] * len(joints),
                                                  good))
                    if not client.spin_until(lambda: any(stamp_ns(c) == good for c in
                                                         client.commands[seen:]), 5.0):
                        found.append('the good sample after the fuzz was not answered')
                    print(f'{len(joints)} joint(s), seed {seed}: {sent.count} sent, '
                          f'{taken} taken, rejected (oracle) {sent.expected}, '
                          f'{len(client.commands)} commands checked: '
                          + ('ok' if not found else '; '.join(found[:5])))
                    failures += bool(found)
                    totals['sent'] += sent.count
                    totals['taken'] += taken
                    totals['rejected'] += sum(sent.expected.values())
                    totals['commands'] += len(client.commands)
                if 'Traceback' in procs.log('controller'):
                    print(procs.log('controller'))
                    failures += 1
            finally:
                client.close()
                procs.kill_all()
    print(f'total: {totals}; {failures} failed run(s)')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
