"""Bench of the live loop over DDS (separate processes, private ROS_DOMAIN_ID).

1. Round trip joint_states → effort_commands through ``tdc_controller`` against a bare
   rclpy echo node (a plain executor-spun node that answers each JointState with one),
   measured in the same run by the same probe: median and p99, and their ratio
   (target: median ≤ 1.2× the echo's).
2. Lockstep periods per second of ``tdc_plant_sim`` + ``tdc_controller`` (target ≥ 2000),
   from the plant's own log of its first and last period.

Usage: ``.venv/bin/python bench/bench_ros_loop.py [--samples 2000] [--lockstep-seconds 5]``
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'


def echo_main() -> None:
    """The baseline: the smallest rclpy node that answers joint_states with a command."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node('echo')
    publisher = node.create_publisher(JointState, 'effort_commands', 10)

    def answer(msg: JointState) -> None:
        publisher.publish(JointState(header=msg.header, name=msg.name, effort=msg.position))
    node.create_subscription(JointState, 'joint_states', answer,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def round_trips(env: dict[str, str], command: list[str], samples: int, log: Path
                ) -> np.ndarray:
    """Start ``command``; send ``samples`` joint_states one at a time, time each answer."""
    import rclpy
    from rclpy.context import Context
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    sys.path.insert(0, str(REPO / 'src'))
    from tdc_control.ros_params import DedicatedSubscription

    context = Context()
    rclpy.init(context=context, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('bench_probe', context=context)
    answers: list[tuple[int, float]] = []

    def on_command(msg: JointState) -> None:
        answers.append((msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec,
                        time.perf_counter()))
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    inbox = DedicatedSubscription(node, JointState, 'effort_commands', on_command, qos)
    publisher = node.create_publisher(JointState, 'joint_states', qos)
    with open(log, 'wb') as out:
        process = subprocess.Popen(command, env=env, stdout=out, stderr=subprocess.STDOUT)
    latencies = []
    try:
        deadline = time.monotonic() + 30.0
        while publisher.get_subscription_count() == 0 or inbox.subscription.get_publisher_count(
                ) == 0:
            if time.monotonic() > deadline:
                raise RuntimeError(f'{command[0]} did not come up: {log.read_text()}')
            time.sleep(0.01)
        msg = JointState(name=['joint1'], position=[0.0], velocity=[0.0], effort=[9.80665])
        for i in range(samples + 200):                 # the first 200: warm-up, discarded
            stamp = 10**9 + i * 10**6
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
            seen = len(answers)
            sent = time.perf_counter()
            publisher.publish(msg)
            limit = sent + 1.0
            while time.perf_counter() < limit:
                if len(answers) > seen and answers[-1][0] == stamp:
                    break
                time.sleep(0)
            else:
                time.sleep(0.05)                       # lost: the next sample, later
                continue
            if i >= 200:
                latencies.append(answers[-1][1] - sent)
            time.sleep(0.0002)
    finally:
        process.send_signal(2)
        try:
            process.wait(10.0)
        except subprocess.TimeoutExpired:
            process.kill()
        inbox.close()
        node.destroy_node()
        context.try_shutdown()
    return np.array(latencies)


def lockstep_rate(env: dict[str, str], seconds: float, logs: Path,
                  publish_clock: bool = True) -> float:
    """Periods per second of a lockstep run (plant log: 'lockstep: starting' → 'done')."""
    from tdc_control.commands.demo import executable, ros_args
    controller = subprocess.Popen(
        [executable('tdc_controller')] + ros_args([CONFIG / 'tdcim.yaml'], {}), env=env,
        stdout=open(logs / 'controller.log', 'wb'), stderr=subprocess.STDOUT)
    try:
        plant = subprocess.run(
            [executable('tdc_plant_sim')] + ros_args(
                [CONFIG / 'arm_1dof.yaml'], {'duration': seconds, 'wait_for_subscribers': 1,
                                             'publish_clock': publish_clock}),
            env=env, capture_output=True, text=True, timeout=120)
    finally:
        controller.send_signal(2)
        try:
            controller.wait(10.0)
        except subprocess.TimeoutExpired:
            controller.kill()
    text = plant.stdout + plant.stderr
    stamps = dict(re.findall(r'\[(\d+\.\d+)\] \[tdc_plant_sim\]: (lockstep: starting|done)',
                             text)[i][::-1] for i in range(2))
    periods = int(re.search(r'done: (\d+) periods', text).group(1))  # type: ignore[union-attr]
    return periods / (float(stamps['done']) - float(stamps['lockstep: starting']))


def main() -> int:
    if '--echo' in sys.argv:
        echo_main()
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=2000)
    parser.add_argument('--lockstep-seconds', type=float, default=5.0)
    args = parser.parse_args()
    sys.path.insert(0, str(REPO / 'src'))
    from tdc_control.commands.demo import executable, private_domain, ros_args

    base = {k: v for k, v in __import__('os').environ.items() if k != 'ROS_DOMAIN_ID'}
    with private_domain(base) as env, tempfile.TemporaryDirectory() as tmp:
        logs = Path(tmp)
        controller_cmd = [executable('tdc_controller')] + ros_args(
            [CONFIG / 'tdcim.yaml'], {'state_timeout': 3600.0, 'max_stamp_gap': 0.0})
        echo_cmd = [sys.executable, str(Path(__file__).resolve()), '--echo']
        echo = round_trips(env, echo_cmd, args.samples, logs / 'echo.log')
        ctl = round_trips(env, controller_cmd, args.samples, logs / 'controller.log')
        rate = lockstep_rate(env, args.lockstep_seconds, logs)
        rate_no_clock = lockstep_rate(env, args.lockstep_seconds, logs, publish_clock=False)
    rows = [('bare rclpy echo', echo), ('tdc_controller', ctl)]
    print(f'round trip joint_states → effort_commands ({args.samples} samples each, '
          'one outstanding)')
    print(f'  {"":<18}{"answered":>10}{"median [µs]":>14}{"p99 [µs]":>12}')
    for name, values in rows:
        p50, p99 = np.percentile(values, [50, 99]) * 1e6
        print(f'  {name:<18}{len(values):>10}{p50:>14.0f}{p99:>12.0f}')
    ratio50 = np.median(ctl) / np.median(echo)
    ratio99 = np.percentile(ctl, 99) / np.percentile(echo, 99)
    print(f'  ratio controller/echo: median {ratio50:.2f}× (target ≤ 1.2×), p99 {ratio99:.2f}×')
    print(f'lockstep (tdc_plant_sim + tdc_controller, {args.lockstep_seconds:g} s simulated): '
          f'{rate:.0f} periods/s with /clock, {rate_no_clock:.0f} without (target ≥ 2000)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
