"""``tdc bag play`` to a subscriber already running gets every message: by default the player
waits until its publishers' matched subscriptions settle before the first one (rosbag2's own
``talker`` test bag lost 4 and 6 of its 10 ``/topic`` messages this way)."""

from __future__ import annotations

import subprocess
import threading
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import String

from tdc_control.bag.metadata import default_qos
from tdc_control.bag.player import PlayOptions
from tdc_control.bag.writer import BagWriter
from tdc_control.ros.processes import executable

pytestmark = pytest.mark.ros

COUNT = 10
SPACING_NS = 50_000_000     # 20 Hz: the whole bag in half a second
RUNS = 4


def talker_bag(directory: Path) -> Path:
    """Like rosbag2's talker test bag: ``/topic``, std_msgs/String 'Hello World: N'."""
    with BagWriter(directory) as writer:
        writer.add_topic('/topic', 'std_msgs/msg/String', [default_qos()])
        for k in range(COUNT):
            data = serialize_message(String(data=f'Hello World: {k + 1}'))
            writer.write('/topic', data, 1_000_000_000 + k * SPACING_NS)
    return directory


def test_the_default_waits_for_discovery_and_delay_zero_does_not() -> None:
    assert PlayOptions().delay_s is None
    assert PlayOptions(delay_s=0.0).delay_s == 0.0


def test_a_running_subscriber_gets_every_message_of_each_play(
        ros_env: dict[str, str], tmp_path: Path) -> None:
    bag = talker_bag(tmp_path / 'talker')
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    received: list[str] = []
    lock = threading.Lock()
    executor = SingleThreadedExecutor(context=context)
    node = rclpy.create_node('listener', context=context)
    spinner = None

    def on_message(message: String) -> None:
        with lock:
            received.append(message.data)
    try:
        node.create_subscription(String, '/topic', on_message,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        per_run = []
        for _ in range(RUNS):
            with lock:
                received.clear()
            done = subprocess.run([executable('tdc'), 'bag', 'play', str(bag)], env=ros_env,
                                  capture_output=True, text=True, timeout=120)
            assert done.returncode == 0, done.stderr
            # the player waited for the acknowledgements before it exited; the callbacks
            # may still be on their way through the executor
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline:
                with lock:
                    if len(received) >= COUNT:
                        break
                time.sleep(0.05)
            with lock:
                per_run.append(list(received))
        expected = [f'Hello World: {k + 1}' for k in range(COUNT)]
        assert per_run == [expected] * RUNS, [len(r) for r in per_run]
    finally:
        executor.shutdown()
        if spinner is not None:
            spinner.join(timeout=10)
        node.destroy_node()
        context.try_shutdown()
