"""The smallest responders that can close a loop over DDS: what a host gives Python at best.

Each answers every ``joint_states`` message on ``effort_commands`` with a JointState carrying
the same header, names and effort (the applied effort it was sent: hold), on the nodes' QoS
(:data:`~tdc_control.ros.qos.SENSOR` in, :data:`~tdc_control.ros.qos.STREAM` out).

- ``raw``: the floor. A one-entity wait set on the main thread; each state is taken as CDR
  bytes and the same bytes are published as the command. No executor, no message objects,
  no parameter services.
- ``executor``: an ordinary rclpy node, ``rclpy.spin`` and a callback that builds the answer.

Measured beside ``tdc_controller`` through the same plant on the same host, the echo tells
what belongs to Python + DDS on that host and what to the controller: the benchmarks
(``bench/bench_ros_loop.py``) and the real-time tests take their baselines from it.

Usage::

    python -m tdc_control.ros.echo_responder --echo raw [--priority 50] [--cpus 1]
        [--cpu-dma-latency 0] [--busy-poll 0.001] [--ros-args ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

KINDS = ('raw', 'executor')


def responder_settings(priority: int, cpus: Sequence[int], cpu_dma_latency: int,
                       logger: Any) -> Any:
    """The settings a node takes from ``thread_priority`` / ``cpu_affinity`` /
    ``cpu_dma_latency``, applied the same way: SCHED_FIFO ``priority`` for the calling (the
    answering) thread and for the middleware's reception threads, every thread on ``cpus``,
    and the CPU latency request, returned (close it on shutdown)."""
    from tdc_control.ros.realtime import apply_process_settings, set_thread_priority
    set_thread_priority(priority, logger)
    return apply_process_settings({'thread_priority': priority, 'cpu_affinity': list(cpus),
                                   'cpu_dma_latency': cpu_dma_latency}, logger)


def settings_arguments(thread_priority: int = 0, cpu_affinity: Sequence[int] = (),
                       cpu_dma_latency: int = -1) -> list[str]:
    """The command-line options that give a responder a node's real-time settings (the
    nodes' parameter names), e.g. ``echo_command('raw', *settings_arguments(**settings))``."""
    return ['--priority', str(thread_priority), '--cpus', ','.join(map(str, cpu_affinity)),
            '--cpu-dma-latency', str(cpu_dma_latency)]


def executor_echo_main(priority: int = 0, cpus: Sequence[int] = (),
                       cpu_dma_latency: int = -1) -> None:
    """Answer each state from an ``rclpy.spin`` callback that builds a JointState."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    from tdc_control.ros.qos import SENSOR, STREAM

    rclpy.init(args=sys.argv)
    node = rclpy.create_node('echo')
    publisher = node.create_publisher(JointState, 'effort_commands', STREAM)

    def answer(msg: JointState) -> None:
        publisher.publish(JointState(header=msg.header, name=msg.name, effort=msg.effort))
    node.create_subscription(JointState, 'joint_states', answer, SENSOR)
    latency = responder_settings(priority, cpus, cpu_dma_latency, node.get_logger())
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        latency.close()
        node.destroy_node()
        rclpy.try_shutdown()


def raw_echo_main(priority: int = 0, cpus: Sequence[int] = (), cpu_dma_latency: int = -1,
                  busy_poll_s: float = 0.0) -> None:
    """Answer each state with its own CDR bytes from a one-entity wait set.

    ``busy_poll_s`` > 0: after each answer the wait set is polled (timeout 0) for up to that
    long, as the controller's ``realtime.busy_poll`` does.
    """
    import rclpy
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from sensor_msgs.msg import JointState

    from tdc_control.ros.qos import SENSOR, STREAM

    rclpy.init(args=sys.argv)
    node = rclpy.create_node('echo_raw', start_parameter_services=False, enable_rosout=False)
    publisher = node.create_publisher(JointState, 'effort_commands', STREAM)
    subscription = node.create_subscription(JointState, 'joint_states', lambda _: None,
                                            SENSOR, raw=True)
    latency = responder_settings(priority, cpus, cpu_dma_latency, node.get_logger())
    context, handle = node.context, subscription.handle
    wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, context.handle)
    publish = publisher.publish
    poll_until = 0.0
    try:
        while context.ok():
            wait_set.clear_entities()
            wait_set.add_subscription(handle)
            wait_set.wait(0 if busy_poll_s and time.monotonic() < poll_until else 100_000_000)
            answered = False
            while (taken := handle.take_message(JointState, True)) is not None:
                publish(taken[0])
                answered = True
            if answered and busy_poll_s:
                poll_until = time.monotonic() + busy_poll_s
    except (KeyboardInterrupt, Exception):  # noqa: BLE001 - shutdown interrupts the wait
        pass
    finally:
        latency.close()
        node.destroy_node()
        rclpy.try_shutdown()


def echo_command(kind: str, *extra: str) -> list[str]:
    """The command line that runs responder ``kind`` in a process of its own."""
    if kind not in KINDS:
        raise ValueError(f'echo kind: {kind!r}, expected one of {", ".join(KINDS)}')
    return [sys.executable, '-m', 'tdc_control.ros.echo_responder', '--echo', kind, *extra]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--echo', choices=KINDS, default='raw')
    parser.add_argument('--priority', type=int, default=0, help='SCHED_FIFO priority (0: none)')
    parser.add_argument('--cpus', default='', help='CPUs to pin to, comma separated')
    parser.add_argument('--cpu-dma-latency', type=int, default=-1,
                        help='CPU latency request in µs (-1: none)')
    parser.add_argument('--busy-poll', type=float, default=0.0,
                        help='raw: poll for this long (s) after each answer')
    options, _ = parser.parse_known_args(argv)      # the rest: --ros-args for rclpy
    cpus = [int(c) for c in options.cpus.split(',') if c]
    if options.echo == 'raw':
        raw_echo_main(options.priority, cpus, options.cpu_dma_latency, options.busy_poll)
    else:
        executor_echo_main(options.priority, cpus, options.cpu_dma_latency)
    return 0


if __name__ == '__main__':
    sys.exit(main())
