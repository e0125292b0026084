"""Bench of the live loop over DDS (separate processes, private ROS_DOMAIN_ID).

1. Round trip joint_states → effort_commands through ``tdc_controller`` against a bare
   rclpy echo node (a plain executor-spun node that answers each JointState with one),
   measured in the same run by the same probe: median and p99, and their ratio
   (target: median ≤ 1.2× the echo's).
2. Lockstep periods per second of ``tdc_plant_sim`` + ``tdc_controller`` (target ≥ 2000),
   from the plant's own log of its first and last period: with the defaults, without
   /clock, with ``cpu_dma_latency`` 0 (no CPU idle states; see ``tdc_control.realtime``)
   and with that plus SCHED_FIFO and a core each, in alternating rounds.
3. Real time at 1 kHz: ``tdc_plant_sim`` in ``realtime`` mode answered by ``tdc_controller``
   and, in alternating rounds of the same run, by the bare echo (same SCHED_FIFO priority
   and core), each also with ``cpu_dma_latency`` 0 on both sides; each round
   ``--realtime-seconds`` long: the fraction of states answered before the next one (the
   issue's target: 99 %) and the plant's timing percentiles. The echo is what Python + DDS
   on this host give at best, so the difference between the two is what the controller
   costs; the CPU time the hypervisor stole during each round (``steal`` of /proc/stat)
   tells a busy host from a quiet one.

Usage: ``.venv/bin/python bench/bench_ros_loop.py [--samples 2000] [--lockstep-rounds 3]
[--lockstep-seconds 3] [--realtime-rounds 3] [--realtime-seconds 5]
[--only round_trip|lockstep|realtime]``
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


def echo_main(priority: int = 0, cpus: list[int] | None = None,
              cpu_dma_latency: int = -1) -> None:
    """The baseline: the smallest rclpy node that answers joint_states with a command
    (its effort: the applied effort it was sent, i.e. hold), optionally SCHED_FIFO
    ``priority`` on ``cpus`` and a CPU latency request, like the nodes' ``thread_priority``
    / ``cpu_affinity`` / ``cpu_dma_latency``."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from tdc_control.realtime import CpuLatencyRequest, set_cpu_affinity, set_thread_priority

    rclpy.init()
    node = rclpy.create_node('echo')
    publisher = node.create_publisher(JointState, 'effort_commands', 10)

    def answer(msg: JointState) -> None:
        publisher.publish(JointState(header=msg.header, name=msg.name, effort=msg.effort))
    node.create_subscription(JointState, 'joint_states', answer,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    set_thread_priority(priority, node.get_logger())
    set_cpu_affinity(cpus or [], node.get_logger())
    latency = CpuLatencyRequest(cpu_dma_latency, node.get_logger())
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        latency.close()
        node.destroy_node()
        rclpy.try_shutdown()


def interrupt(process: subprocess.Popen[bytes]) -> None:
    """SIGINT (the nodes' clean shutdown), SIGKILL if it is not gone within 10 s."""
    process.send_signal(2)
    try:
        process.wait(10.0)
    except subprocess.TimeoutExpired:
        process.kill()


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
        interrupt(process)
        inbox.close()
        node.destroy_node()
        context.try_shutdown()
    return np.array(latencies)


def lockstep_rate(env: dict[str, str], seconds: float, logs: Path,
                  plant_settings: dict[str, object], controller_settings: dict[str, object]
                  ) -> float:
    """Periods per second of a lockstep run (plant log: 'lockstep: starting' → 'done')."""
    from tdc_control.commands.demo import executable, ros_args
    controller = subprocess.Popen(
        [executable('tdc_controller')] + ros_args([CONFIG / 'tdcim.yaml'], controller_settings),
        env=env, stdout=open(logs / 'controller.log', 'wb'), stderr=subprocess.STDOUT)
    try:
        plant = subprocess.run(
            [executable('tdc_plant_sim')] + ros_args(
                [CONFIG / 'arm_1dof.yaml'], {'duration': seconds, 'wait_for_subscribers': 1,
                                             **plant_settings}),
            env=env, capture_output=True, text=True, timeout=120)
    finally:
        interrupt(controller)
    text = plant.stdout + plant.stderr
    stamps = dict(re.findall(r'\[(\d+\.\d+)\] \[tdc_plant_sim\]: (lockstep: starting|done)',
                             text)[i][::-1] for i in range(2))
    periods = int(re.search(r'done: (\d+) periods', text).group(1))  # type: ignore[union-attr]
    return periods / (float(stamps['done']) - float(stamps['lockstep: starting']))


# As test_ros_realtime sets up a real-time loop (ros2_control's way): SCHED_FIFO, own cores.
PLANT_RT: dict[str, object] = {'thread_priority': 50, 'cpu_affinity': [0]}
RESPONDER_PRIORITY, RESPONDER_CPUS = 50, [1]
CONTROLLER_RT: dict[str, object] = {'thread_priority': RESPONDER_PRIORITY,
                                    'cpu_affinity': RESPONDER_CPUS}
NO_IDLE: dict[str, object] = {'cpu_dma_latency': 0}

# (name, plant settings, controller settings) of the lockstep rows
LOCKSTEP_SETTINGS: tuple[tuple[str, dict[str, object], dict[str, object]], ...] = (
    ('defaults', {}, {}),
    ('defaults, no /clock', {'publish_clock': False}, {}),
    ('cpu_dma_latency 0', NO_IDLE, NO_IDLE),
    ('+ priority, cores', {**NO_IDLE, **PLANT_RT}, {**NO_IDLE, **CONTROLLER_RT}),
)


def lockstep_table(env: dict[str, str], rounds: int, seconds: float, logs: Path) -> None:
    print(f'lockstep (tdc_plant_sim + tdc_controller, {seconds:g} s simulated), {rounds} '
          'rounds alternating: periods/s (target ≥ 2000)')
    rates: dict[str, list[float]] = {name: [] for name, _, _ in LOCKSTEP_SETTINGS}
    for _ in range(rounds):
        for name, plant, controller in LOCKSTEP_SETTINGS:
            rates[name].append(lockstep_rate(env, seconds, logs, plant, controller))
    for name, values in rates.items():
        print(f'  {name:<22} median {np.median(values):>6.0f}   rounds '
              + ' '.join(f'{v:.0f}' for v in values))


def steal_ticks() -> int:
    """CPU time stolen by the hypervisor so far, all CPUs (clock ticks, /proc/stat)."""
    with open('/proc/stat') as stat:
        fields = stat.readline().split()
    return int(fields[8]) if fields[0] == 'cpu' and len(fields) > 8 else 0


def realtime_round(env: dict[str, str], responder: list[str], seconds: float, logs: Path,
                   plant_settings: dict[str, object]) -> dict[str, float]:
    """One real-time run of the plant answered by ``responder``: answered fraction,
    plant timing percentiles (µs), stolen ticks."""
    from tdc_control.commands.demo import executable, ros_args
    process = subprocess.Popen(responder, env=env, stdout=open(logs / 'responder.log', 'wb'),
                               stderr=subprocess.STDOUT)
    stolen = steal_ticks()
    try:
        plant = subprocess.run(
            [executable('tdc_plant_sim')] + ros_args(
                [CONFIG / 'arm_1dof.yaml'],
                {'mode': 'realtime', 'duration': seconds, 'wait_for_subscribers': 1,
                 'command_timeout': 0.1, **plant_settings}),
            env=env, capture_output=True, text=True, timeout=120)
    finally:
        stolen = steal_ticks() - stolen
        interrupt(process)
    text = plant.stdout + plant.stderr
    done = re.search(r'answered (\d+)/(\d+)', text)
    if done is None:
        raise RuntimeError(f'real-time plant run failed: {text}')
    result = {'answered': int(done.group(1)) / max(int(done.group(2)), 1),
              'steal_ticks': float(stolen)}
    result.update({key: float(value) for key, value in re.findall(
        r'(tick_late_p99_us|answer_p50_us|answer_p99_us) ([0-9.e+]+)', text)})
    return result


def realtime_table(env: dict[str, str], rounds: int, seconds: float, logs: Path) -> None:
    """Rows: each responder with SCHED_FIFO and a core each (as test_ros_realtime), and
    with ``cpu_dma_latency`` 0 on top, alternating within every round."""
    from tdc_control.commands.demo import executable, ros_args
    echo = [sys.executable, str(Path(__file__).resolve()), '--echo', '--priority',
            str(RESPONDER_PRIORITY), '--cpus', ','.join(map(str, RESPONDER_CPUS))]
    def controller(settings: dict[str, object]) -> list[str]:
        return [executable('tdc_controller')] + ros_args(
            [CONFIG / 'tdcim.yaml'], {'m_bar': [0.3], **CONTROLLER_RT, **settings})
    rows = {
        'echo': (echo, PLANT_RT),
        'tdc_controller': (controller({}), PLANT_RT),
        'echo, no idle': (echo + ['--cpu-dma-latency', '0'], {**PLANT_RT, **NO_IDLE}),
        'tdc_controller, no idle': (controller(NO_IDLE), {**PLANT_RT, **NO_IDLE}),
    }
    print(f'real time 1 kHz, {seconds:g} s per round, {rounds} rounds alternating '
          '(answered before the next state; target 99 %)')
    print(f'  {"round":<7}{"responder":<25}{"answered":>10}{"answer p50":>12}'
          f'{"answer p99":>12}{"tick late p99":>15}{"steal":>8}')
    results: dict[str, list[float]] = {name: [] for name in rows}
    for index in range(rounds):
        for name, (command, plant) in rows.items():
            row = realtime_round(env, command, seconds, logs, plant)
            results[name].append(row['answered'])
            print(f'  {index + 1:<7}{name:<25}{100 * row["answered"]:>9.2f}%'
                  f'{row.get("answer_p50_us", float("nan")):>10.0f}µs'
                  f'{row.get("answer_p99_us", float("nan")):>10.0f}µs'
                  f'{row.get("tick_late_p99_us", float("nan")):>13.0f}µs'
                  f'{row["steal_ticks"]:>8.0f}')
    for name, fractions in results.items():
        print(f'  {name:<25} answered: median {100 * np.median(fractions):.2f} %, '
              f'best {100 * max(fractions):.2f} %')


def print_round_trips(echo: np.ndarray, ctl: np.ndarray, samples: int) -> None:
    print(f'round trip joint_states → effort_commands ({samples} samples each, '
          'one outstanding)')
    print(f'  {"":<18}{"answered":>10}{"median [µs]":>14}{"p99 [µs]":>12}')
    for name, values in (('bare rclpy echo', echo), ('tdc_controller', ctl)):
        p50, p99 = np.percentile(values, [50, 99]) * 1e6
        print(f'  {name:<18}{len(values):>10}{p50:>14.0f}{p99:>12.0f}')
    ratio50 = np.median(ctl) / np.median(echo)
    ratio99 = np.percentile(ctl, 99) / np.percentile(echo, 99)
    print(f'  ratio controller/echo: median {ratio50:.2f}× (target ≤ 1.2×), p99 {ratio99:.2f}×')


def main() -> int:
    sys.path.insert(0, str(REPO / 'src'))
    if '--echo' in sys.argv:
        arguments = argparse.ArgumentParser()
        arguments.add_argument('--echo', action='store_true')
        arguments.add_argument('--priority', type=int, default=0)
        arguments.add_argument('--cpus', default='')
        arguments.add_argument('--cpu-dma-latency', type=int, default=-1)
        options = arguments.parse_args()
        echo_main(options.priority, [int(c) for c in options.cpus.split(',') if c],
                  options.cpu_dma_latency)
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=2000)
    parser.add_argument('--lockstep-seconds', type=float, default=3.0)
    parser.add_argument('--lockstep-rounds', type=int, default=3)
    parser.add_argument('--realtime-rounds', type=int, default=3)
    parser.add_argument('--realtime-seconds', type=float, default=5.0)
    parser.add_argument('--only', choices=('round_trip', 'lockstep', 'realtime'),
                        help='run one part only')
    args = parser.parse_args()
    sys.path.insert(0, str(REPO / 'src'))
    from tdc_control.commands.demo import executable, private_domain, ros_args

    base = {k: v for k, v in __import__('os').environ.items() if k != 'ROS_DOMAIN_ID'}
    parts = [args.only] if args.only else ['round_trip', 'lockstep', 'realtime']
    with private_domain(base) as env, tempfile.TemporaryDirectory() as tmp:
        logs = Path(tmp)
        if 'round_trip' in parts:
            controller_cmd = [executable('tdc_controller')] + ros_args(
                [CONFIG / 'tdcim.yaml'], {'state_timeout': 3600.0, 'max_stamp_gap': 0.0})
            echo_cmd = [sys.executable, str(Path(__file__).resolve()), '--echo']
            echo = round_trips(env, echo_cmd, args.samples, logs / 'echo.log')
            ctl = round_trips(env, controller_cmd, args.samples, logs / 'controller.log')
            print_round_trips(echo, ctl, args.samples)
        if 'lockstep' in parts:
            lockstep_table(env, args.lockstep_rounds, args.lockstep_seconds, logs)
        if 'realtime' in parts:
            realtime_table(env, args.realtime_rounds, args.realtime_seconds, logs)
    return 0


if __name__ == '__main__':
    sys.exit(main())
