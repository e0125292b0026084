"""``realtime.busy_poll``: after each message the input thread polls its wait set without
sleeping (timeout 0) for that long, then waits sleeping again; with 0 it never polls.

What the thread asks of its wait set is recorded (a wrapper around rclpy's WaitSet), so
the test checks the structure, not a timing: in-process, one publisher and one
:class:`~tdc_control.ros.input.DedicatedSubscription` on a private domain.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import pytest

from tdc_control.ros import input as input_module

pytestmark = pytest.mark.ros

MESSAGES = 3


class RecordingWaitSet:
    """rclpy's WaitSet (from ``real``), noting the timeout (ns) of every wait; the
    callback notes each message taken."""

    real: Any = input_module._rclpy
    log: list[int | str] = []

    def __init__(self, *args: Any) -> None:
        self._inner = RecordingWaitSet.real.WaitSet(*args)

    def wait(self, timeout_ns: int) -> None:
        RecordingWaitSet.log.append(timeout_ns)
        self._inner.wait(timeout_ns)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


@pytest.fixture
def node(ros_env: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    import rclpy
    from rclpy.context import Context
    monkeypatch.setattr(input_module, '_rclpy', SimpleNamespace(WaitSet=RecordingWaitSet))
    RecordingWaitSet.log = []
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    created = rclpy.create_node('busy_poll_test', context=context)
    try:
        yield created
    finally:
        created.destroy_node()
        context.try_shutdown()


def run(node: Any, busy_poll_s: float) -> list[int | str]:
    """Send MESSAGES messages, one after each is taken; the wait set's log afterwards."""
    from std_msgs.msg import Int32

    from tdc_control.ros import qos
    taken = threading.Semaphore(0)

    def callback(msg: Any) -> None:
        RecordingWaitSet.log.append('taken')
        taken.release()
    publisher = node.create_publisher(Int32, 'busy_poll_topic', qos.STREAM)
    subscription = input_module.DedicatedSubscription(
        node, Int32, 'busy_poll_topic', callback, qos.SENSOR, watchdog=(0.05, lambda: None),
        busy_poll_s=busy_poll_s)
    try:
        deadline = time.monotonic() + 30.0
        while subscription.subscription.get_publisher_count() == 0 or (
                publisher.get_subscription_count() == 0):
            assert time.monotonic() < deadline, 'the subscription did not match'
            time.sleep(0.01)
        for value in range(MESSAGES):
            publisher.publish(Int32(data=value))
            assert taken.acquire(timeout=10.0), f'message {value} was not taken'
            time.sleep(2 * busy_poll_s + 0.1)          # the window, then sleeping waits
    finally:
        subscription.close()
        node.destroy_publisher(publisher)
    return list(RecordingWaitSet.log)


def test_busy_poll_polls_after_each_message_then_sleeps_again(node: Any) -> None:
    log = run(node, 0.02)
    assert log.count('taken') == MESSAGES
    period_ns = 50_000_000                         # the watchdog's period
    first = log.index('taken')
    assert all(entry == period_ns for entry in log[:first])    # before any message: asleep
    for start in [i for i, entry in enumerate(log) if entry == 'taken']:
        after = log[start + 1:]
        ends = [i for i, entry in enumerate(after) if entry != 0]
        # polls (timeout 0) right after the message, then (the window over, long before
        # the next message) a sleeping wait again
        assert after[0] == 0 and ends and after[ends[0]] == period_ns, after[:5]


def test_no_busy_poll_never_polls(node: Any) -> None:
    log = run(node, 0.0)
    assert log.count('taken') == MESSAGES
    assert 0 not in log
