"""tdc_controller as a separate process, driven by this process as a fake plant over DDS.

One controller process for the module (two joints); each test starts its own run with an
earlier stamp than the last one (time going backwards resets the controller, which is
itself under test).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from support.jtc_model import JtcModel, Msg, Point
from support.ros import (
    CONFIG,
    Client,
    Processes,
    joint_state,
    module_ros_env,
    stamp_ns,
    values,
)
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from tdc_control.reference.generators import Reference

__all__ = ['module_ros_env']
pytestmark = pytest.mark.ros

JOINTS = ('a', 'b')
PERIOD_NS = 1_000_000
PARAMS = {'joints': list(JOINTS), 'max_stamp_gap': 0.05, 'state_timeout': 0.3,
          'reference.generator': 'eq33'}
_bases = itertools.count()


def fresh_base() -> int:
    """A stamp (ns) earlier than any used before in this module: a new run."""
    return (5000 - 100 * next(_bases)) * 1_000_000_000


@pytest.fixture(scope='module')
def rig(module_ros_env: dict[str, str], tmp_path_factory: pytest.TempPathFactory
        ) -> Iterator[tuple[Client, Processes]]:
    procs = Processes(module_ros_env, Path(tmp_path_factory.mktemp('controller')))
    client = Client(module_ros_env)
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'], PARAMS)
        assert client.spin_until(lambda: client.command_sub.get_publisher_count() > 0
                                 and client.node.count_subscribers('joint_states') > 0,
                                 30.0), procs.log('controller')
        run(client, 9000 * 1_000_000_000, 3)             # warm-up: every path matched
        yield client, procs
    finally:
        client.close()
        procs.kill_all()


def tick(client: Client, msg: object, timeout: float = 2.0, reliable: bool = True
         ) -> np.ndarray | None:
    """Publish one joint_states message; the effort answering it (by stamp) or None."""
    from sensor_msgs.msg import JointState
    stamp = stamp_ns(msg)  # type: ignore[arg-type]
    seen = len(client.commands)
    publisher = client.publisher('joint_states', JointState, reliable)
    publisher.publish(msg)
    answered: list[np.ndarray] = []

    def done() -> bool:
        for command in client.commands[seen:]:
            if stamp_ns(command) == stamp:
                effort = dict(zip(command.name, command.effort))
                answered.append(np.array([effort[j] for j in JOINTS]))
                return True
        return False
    if client.spin_until(done, min(timeout, 0.25)):
        return answered[0]
    # re-sent with the same stamp, as the lockstep plant does: answered once, never stepped
    # twice (a message can be lost while a new publisher is being matched)
    publisher.publish(msg)
    return answered[0] if client.spin_until(done, timeout) else None


def run(client: Client, base: int, ticks: int, names: Sequence[str] = JOINTS,
        extra: bool = False, reliable: bool = True, period_ns: int = PERIOD_NS
        ) -> np.ndarray:
    """Feed ``ticks`` samples ``period_ns`` apart of a plant that tracks perfectly and
    reports as effort the last command; return the efforts (ticks × joints)."""
    reference = Reference('eq33', 2)
    efforts: list[np.ndarray] = []
    last = np.array([0.0, 0.0])
    for k in range(ticks):
        sample = reference.sample(k * period_ns * 1e-9)
        pos = dict(zip(JOINTS, sample.position + np.array([0.001, -0.002]) * k / ticks))
        vel = dict(zip(JOINTS, sample.velocity))
        eff = dict(zip(JOINTS, last))
        order = list(names) + (['extra_joint'] if extra else [])
        msg = joint_state(order, [pos.get(n, 9.0) for n in order],
                          [vel.get(n, 0.0) for n in order], [eff.get(n, 0.0) for n in order],
                          base + k * period_ns)
        effort = tick(client, msg, reliable=reliable)
        assert effort is not None, f'tick {k} not answered'
        efforts.append(effort)
        last = effort
    return np.array(efforts)


def wait_diag(client: Client, predicate: object, timeout: float = 3.0) -> dict[str, str]:
    found: list[dict[str, str]] = []

    def done() -> bool:
        status = client.latest_diagnostic('tdc_controller')
        if status is not None and predicate(values(status), status):  # type: ignore[operator]
            found.append(values(status))
            return True
        return False
    assert client.spin_until(done, timeout), client.latest_diagnostic('tdc_controller')
    return found[0]


def test_permuted_order_and_extra_joints_give_identical_efforts(rig: tuple) -> None:
    client, _ = rig
    in_order = run(client, fresh_base(), 30)
    permuted = run(client, fresh_base(), 30, names=('b', 'a'), extra=True)
    assert np.abs(in_order).max() > 0.1            # the law did something
    np.testing.assert_array_equal(permuted, in_order)


def test_best_effort_and_reliable_publishers_are_both_answered(rig: tuple) -> None:
    client, _ = rig
    reliable = run(client, fresh_base(), 10, reliable=True)
    best_effort = run(client, fresh_base(), 10, reliable=False)
    np.testing.assert_array_equal(best_effort, reliable)


@pytest.mark.parametrize('kind', ['non_finite', 'missing_joint', 'duplicate_names',
                                  'length_mismatch'])
def test_bad_sample_gives_no_command_and_is_counted(rig: tuple, kind: str) -> None:
    client, _ = rig
    base = fresh_base()
    run(client, base, 5)
    stamp = base + 5 * PERIOD_NS
    bad = {
        'non_finite': joint_state(JOINTS, [0.0, math.nan], [], [], stamp),
        'missing_joint': joint_state(['a'], [0.0], [], [], stamp),
        'duplicate_names': joint_state(['a', 'b', 'a'], [0.0, 0.0, 0.0], [], [], stamp),
        'length_mismatch': joint_state(JOINTS, [0.0, 0.0], [0.0], [], stamp),
    }[kind]
    before = client.latest_diagnostic('tdc_controller')
    count_before = int(values(before).get(f'rejected.{kind}', 0)) if before else 0
    assert tick(client, bad, timeout=0.5) is None
    # the loop goes on: the next good sample is answered
    assert tick(client, joint_state(JOINTS, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
                                    stamp + PERIOD_NS)) is not None
    counted = wait_diag(client, lambda v, s: int(v.get(f'rejected.{kind}', 0)) > count_before)
    assert int(counted[f'rejected.{kind}']) == count_before + 2   # tick() sent it twice
    for command in client.commands:
        assert all(math.isfinite(e) for e in command.effort)


def test_stamp_gap_is_reported_and_answered(rig: tuple) -> None:
    """The mapping only (the supervisor's branches are tested in test_loop.py): a stamp gap
    is counted in /diagnostics and the resumed samples are answered."""
    client, _ = rig
    base = fresh_base()
    run(client, base, 5)
    faults = int(values(client.latest_diagnostic('tdc_controller')).get('fault.stamp_gap', 0))
    run(client, base + 1005 * PERIOD_NS, 3)             # one second later
    diag = wait_diag(client, lambda v, s: int(v.get('fault.stamp_gap', 0)) > faults)
    assert int(diag['fault.stamp_gap']) == faults + 1


def test_states_at_another_period_are_reported_once_while_it_lasts(rig: tuple) -> None:
    """A broadcaster at 500 Hz for a controller with L = 1 ms: found within a second of
    stamps, logged once with the measured period, in /diagnostics until the rate is L."""
    client, procs = rig
    report = 'joint_states arrive every 2 ms (500 Hz) but sample_period is 1 ms'
    logged = procs.log('controller').count(report)
    run(client, fresh_base(), 400, period_ns=2 * PERIOD_NS)         # 0.8 s of stamps
    found = wait_diag(client, lambda v, s: 'sample_period_mismatch' in v, 10.0)
    assert float(found['sample_period_measured_s']) == pytest.approx(0.002)
    assert report in found['sample_period_mismatch']
    assert client.spin_until(lambda: procs.log('controller').count(report) == logged + 1,
                             5.0), procs.log('controller')[-2000:]
    run(client, fresh_base(), 400)                                   # back at 1 kHz
    cleared = wait_diag(client, lambda v, s: 'sample_period_mismatch' not in v
                        and float(v.get('sample_period_measured_s', 0)) == 0.001, 10.0)
    assert 'sample_period_mismatch' not in cleared
    assert procs.log('controller').count(report) == logged + 1       # reported once


def test_state_timeout_puts_the_controller_in_its_fault_state(rig: tuple) -> None:
    client, _ = rig
    run(client, fresh_base(), 5)
    stopped = time.monotonic()
    seen_at: list[float] = []

    def faulted() -> bool:
        for at, array in client.diagnostics:
            for status in array.status:
                if (at > stopped and 'tdc_controller' in status.name
                        and status.level == DiagnosticStatus.ERROR
                        and values(status).get('state') == 'fault'):
                    seen_at.append(at)
                    return True
        return False
    assert client.spin_until(faulted, 3.0)
    assert seen_at[0] - stopped <= 0.3 + 0.15          # state_timeout + watchdog/DDS slack
    assert values(client.latest_diagnostic('tdc_controller'))['last_fault'].startswith(
        'no joint_states')
    run(client, fresh_base(), 3)                        # and it recovers


def test_parameter_changes_are_checked_and_explained(rig: tuple) -> None:
    client, _ = rig
    bad = client.set_parameters({'k_p': [-1.0]})[0]
    assert not bad.successful and 'k_p' in bad.reason and '-1.0' in bad.reason
    bad = client.set_parameters({'law': 'no_such_law'})[0]
    assert not bad.successful and 'no_such_law' in bad.reason and 'tdcim' in bad.reason
    bad = client.set_parameters({'joints': ['x', 'y']})[0]
    assert not bad.successful and 'read-only' in bad.reason
    bad = client.set_parameters({'m_bar': [0.5, 0.5, 0.5]})[0]   # 3 values, 2 joints
    assert not bad.successful and 'm_bar' in bad.reason and 'expected 1 or 2' in bad.reason
    run(client, fresh_base(), 3)                        # still running, old configuration
    applied = int(values(client.latest_diagnostic('tdc_controller'))['configs_applied'])
    good = client.set_parameters({'k_p': [150.0]})[0]
    assert good.successful, good.reason
    run(client, fresh_base(), 3)
    wait_diag(client, lambda v, s: int(v['configs_applied']) == applied + 1)


def test_joint_trajectory_gives_jtc_theta_d_and_rejections_are_counted(rig: tuple) -> None:
    """~/joint_trajectory on lockstep stamps: θ_d in ~/controller_state is the JTC model's
    (test/support/jtc_model.py) at every tick; a refused trajectory is counted by reason and
    the previous one goes on."""
    client, _ = rig
    assert client.set_parameters({'reference.mode': 'trajectory'})[0].successful
    try:
        base = fresh_base()
        publisher = client.publisher('/tdc_controller/joint_trajectory', JointTrajectory)
        model = JtcModel(list(JOINTS), PERIOD_NS)
        # a future stamp (JTC moves at once) and a quintic to a stop, then one with equal
        # times (refused: JTC's "not strictly increasing")
        good = Msg(list(JOINTS), [Point([0.3, -0.2], [0.5, 0.0], [0.0, 1.0], 60 * PERIOD_NS),
                                  Point([0.4, 0.1], [0.0, 0.0], [0.0, 0.0], 120 * PERIOD_NS)],
                   base + 40 * PERIOD_NS)
        bad = Msg(list(JOINTS), [Point([1.0, 1.0], [], [], 10 * PERIOD_NS),
                                 Point([2.0, 2.0], [], [], 10 * PERIOD_NS)], 0)
        sends = {20: good, 60: bad}
        before = values(client.latest_diagnostic('tdc_controller') or DiagnosticStatus())
        rejected_before = int(before.get('reference.trajectory_rejected.time_not_increasing', 0))
        expected, stamps = [], []
        for k in range(220):
            if k in sends:
                msg = sends[k]
                ros = JointTrajectory(joint_names=msg.joint_names)
                ros.header.stamp.sec, ros.header.stamp.nanosec = divmod(msg.stamp, 10**9)
                for p in msg.points:
                    ros.points.append(JointTrajectoryPoint(
                        positions=p.positions, velocities=p.velocities,
                        accelerations=p.accelerations,
                        time_from_start=Duration(sec=0, nanosec=p.time_from_start)))
                publisher.publish(ros)
                client.spin_for(0.3)          # received before the next tick, as the model
                model.topic_callback(msg, base + (k - 1) * PERIOD_NS)
            position = [0.1 + 0.01 * math.sin(0.7 * k), 0.2 + 0.01 * math.cos(0.3 * k)]
            velocity = [0.3 * math.cos(0.5 * k), -0.1]
            stamp = base + k * PERIOD_NS
            if k == 0:
                model.activate(position, velocity)
            expected.append(model.update(stamp, position, velocity).positions)
            stamps.append(stamp)
            assert tick(client, joint_state(JOINTS, position, velocity, [0.0, 0.0],
                                            stamp)) is not None, f'tick {k}'
        assert client.spin_until(lambda: sum(
            1 for s in client.states if int(round(s['stamp'][0] * 1e9)) >= stamps[-1]) > 0, 3.0)
        by_stamp = {int(round(s['stamp'][0] * 1e9)): s['reference'] for s in client.states}
        theta_d = np.array([by_stamp[s] for s in stamps])
        np.testing.assert_allclose(theta_d, np.array(expected), rtol=0, atol=1e-9)
        assert np.abs(theta_d[100] - theta_d[19]).max() > 0.1        # it did move
        np.testing.assert_allclose(theta_d[-1], [0.4, 0.1], atol=1e-12)
        wait_diag(client, lambda v, s: int(v.get(
            'reference.trajectory_rejected.time_not_increasing', 0)) == rejected_before + 1)
    finally:
        assert client.set_parameters({'reference.mode': 'generator'})[0].successful


def test_malformed_bytes_give_no_command_and_are_counted(rig: tuple) -> None:
    """The controller decodes joint_states from the serialized bytes itself: bytes that are
    not a well-formed JointState (published raw: truncated, a name count that lies) are
    rejected as ``malformed`` and never reach the law; the next good sample is answered."""
    from sensor_msgs.msg import JointState

    from tdc_control.ros.raw_cdr.encode import JointStateEncoder
    client, _ = rig
    base = fresh_base()
    run(client, base, 5)
    stamp = base + 5 * PERIOD_NS
    good = JointStateEncoder(JOINTS).encode(stamp, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    # the name count (offset 20: header, stamp, empty frame_id) raised to 1000
    lying = good[:20] + (1000).to_bytes(4, 'little') + good[24:]
    before = client.latest_diagnostic('tdc_controller')
    count_before = int(values(before).get('rejected.malformed', 0)) if before else 0
    publisher = client.publisher('joint_states', JointState)
    seen = len(client.commands)
    for data in (good[:len(good) // 2], lying):
        publisher.publish(data)
        client.spin_for(0.1)             # the controller keeps the newest sample only
    assert all(stamp_ns(c) != stamp for c in client.commands[seen:])
    counted = wait_diag(client, lambda v, s: int(v.get('rejected.malformed', 0))
                        >= count_before + 2)
    assert int(counted['rejected.malformed']) == count_before + 2
    assert tick(client, joint_state(JOINTS, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
                                    stamp + PERIOD_NS)) is not None


def test_serialize_message_bytes_are_answered_as_the_message(rig: tuple) -> None:
    """A bag written by a script through rclpy's serialize_message holds buffers with slack
    bytes after the message; played raw, each is answered exactly as the message itself."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from tdc_control.ros.raw_cdr.encode import JointStateEncoder
    client, _ = rig
    base = fresh_base()
    run(client, base, 5)
    stamp = base + 5 * PERIOD_NS
    # no velocity: serialize_message aligns the empty sequence as if it held values, 8
    # bytes that the message does not have
    msg = joint_state(JOINTS, [0.01, -0.02], [], [0.5, 0.5], stamp)
    data = serialize_message(msg)
    exact = JointStateEncoder(JOINTS, with_velocity=False).encode(stamp, [0.01, -0.02], None,
                                                                  [0.5, 0.5])
    assert len(data) == len(exact) + 8
    seen = len(client.commands)
    client.publisher('joint_states', JointState).publish(data)
    assert client.spin_until(lambda: any(stamp_ns(c) == stamp
                                         for c in client.commands[seen:]), 5.0)
    by_bytes = next(c for c in client.commands[seen:] if stamp_ns(c) == stamp)
    # the same state again as a message: a repeat, answered with the same command
    assert np.array_equal(tick(client, msg), np.array(by_bytes.effort))


def test_state_publish_every_thins_controller_state_only(rig: tuple) -> None:
    """``state_publish_every`` 3 (set at run time): every command still goes out, one
    ~/controller_state per three of them; back to 1, one per command."""
    client, _ = rig
    try:
        assert client.set_parameters({'state_publish_every': 3})[0].successful
        rejected = client.set_parameters({'state_publish_every': 0})[0]
        assert not rejected.successful and 'state_publish_every' in rejected.reason
        base = fresh_base()
        states_before = len(client.states)
        run(client, base, 12)
        assert client.spin_until(lambda: len(client.states) - states_before >= 4, 5.0)
        client.spin_for(0.2)
        stamps = [float(s['stamp'][0]) for s in client.states[states_before:]]
        assert len(stamps) == 4, stamps
        assert np.allclose(np.diff(stamps), 3 * PERIOD_NS * 1e-9, rtol=0, atol=1e-7), stamps
    finally:
        assert client.set_parameters({'state_publish_every': 1})[0].successful
    states_before = len(client.states)
    run(client, fresh_base(), 6)
    assert client.spin_until(lambda: len(client.states) - states_before >= 6, 5.0)
