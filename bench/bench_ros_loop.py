"""Bench of the live loop over DDS (separate processes, private ROS_DOMAIN_ID).

0. **Paced** round trip, as a real-time loop sees it: the probe sends one state every L on a
   fixed schedule (absolute send times) and waits for each answer until the next send; per
   row median, p99, p99.9 and the share answered before the next state, 1 and 6 joints,
   L = 1 ms and 0.5 ms, for the raw-CDR wait-set echo and ``tdc_controller`` in alternating
   rounds, at host defaults, and both again busy-polling after each answer
   (``--busy-poll``, the controller's ``realtime.busy_poll``); ratios to the
   default-settings echo of the same run. Between states the CPUs may go idle, so every
   state pays the wake-up, which the back-to-back rows below never see.
1. Back-to-back round trip (the next state sent the moment the answer is in: not what a
   paced loop sees) joint_states → effort_commands, 1 and 6 joints, through three responders
   running side by side (each in a namespace of its own) and probed in alternating blocks by
   one probe: a **raw-CDR wait-set echo** (the floor of Python over DDS: a one-entity wait set
   on its main thread that takes each state as serialized bytes and republishes the same
   bytes as the command), an **executor-spun echo** (``rclpy.spin``, a callback that builds a
   JointState: what an ordinary rclpy node costs) and ``tdc_controller``. The probe itself
   publishes ready CDR bytes (``tdc_control.ros.raw_cdr``) and waits for each answer on a
   one-entity wait set in its own main thread (no helper thread, no polling), so it adds the
   same small cost to every row. Medians and p99s, and the controller's ratios to the floor
   (targets, median ≤ 1.15×, p99 ≤ 1.3×). The table is run twice: with the
   host's defaults, and with every responder holding ``cpu_dma_latency`` 0 (no CPU idle
   states). Why both: on this VM a responder that does Python work pays for the idle CPU
   it wakes on, several times its tick measured back to back (``bench_tick.py``), while
   the echo, which does almost none, hardly does.
2. Lockstep periods per second of ``tdc_plant_sim`` + ``tdc_controller`` (target ≥ 2500),
   from the plant's own log of its first and last period: with the defaults, without
   /clock, with ``cpu_dma_latency`` 0 (no CPU idle states; see ``tdc_control.ros.realtime``)
   and with that plus SCHED_FIFO and a core each, in alternating rounds; beside them the
   bound 1/(2·one-way hop) = 1/(raw echo RTT), measured in each round: a lockstep period is
   one state out and one command back, so no responder can run faster than that.
3. Real time at 1 kHz: ``tdc_plant_sim`` in ``realtime`` mode answered by ``tdc_controller``
   and, in alternating rounds of the same run, by the raw echo (same SCHED_FIFO priority
   and core), each also with ``cpu_dma_latency`` 0 on both sides; each round
   ``--realtime-seconds`` long: the fraction of states answered before the next one (the
   issue's target: 99 %) and the plant's timing percentiles. The echo is what Python + DDS
   on this host give at best, so the difference between the two is what the controller
   costs; the CPU time the hypervisor stole during each round (``steal`` of /proc/stat)
   tells a busy host from a quiet one.

Usage: ``.venv/bin/python bench/bench_ros_loop.py [--samples 2000] [--blocks 10]
[--lockstep-rounds 3] [--lockstep-seconds 3] [--realtime-rounds 3] [--realtime-seconds 5]
[--only paced|round_trip|lockstep|realtime] [--paced-only] [--states 3000]
[--paced-rounds 6] [--periods-ms 1,0.5] [--joints 1,6] [--busy-poll 0.001]``
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'src'))

from tdc_control.ros.echo_responder import echo_command, settings_arguments  # noqa: E402

CONFIG = REPO / 'config'
# QoS as the nodes use them: the state stream reliable and deep, the responder's input best
# effort, depth 1 (the controller's), its command stream reliable and deep.
STREAM_DEPTH = 1000
WARMUP = 200
STAMP = struct.Struct('<iI')


def _qos() -> tuple[Any, Any]:
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    sensor = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.BEST_EFFORT)
    stream = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE)
    return sensor, stream


def interrupt(process: subprocess.Popen[bytes]) -> None:
    """SIGINT (the nodes' clean shutdown), SIGKILL if it is not gone within 10 s."""
    process.send_signal(2)
    try:
        process.wait(10.0)
    except subprocess.TimeoutExpired:
        process.kill()


@contextlib.contextmanager
def started(commands: dict[str, list[str]], env: dict[str, str], logs: Path
            ) -> Iterator[None]:
    """Start every command (each ``--ros-args`` remapped into namespace ``/<name>``)."""
    processes = []
    try:
        for name, command in commands.items():
            namespace = ['-r', f'__ns:=/{name}']
            args = command + (namespace if '--ros-args' in command else ['--ros-args',
                                                                          *namespace])
            with open(logs / f'{name}.log', 'wb') as out:
                processes.append(subprocess.Popen(args, env=env, stdout=out,
                                                  stderr=subprocess.STDOUT))
        yield
    finally:
        for process in processes:
            interrupt(process)


class Probe:
    """The client: publishes joint_states as ready CDR bytes to ``/<name>/joint_states`` and
    waits for the answer with the same stamp on ``/<name>/effort_commands`` on a one-entity
    wait set, in the calling (main) thread."""

    def __init__(self, env: dict[str, str], names: list[str], joints: list[str]) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from sensor_msgs.msg import JointState

        from tdc_control.ros.raw_cdr.encode import JointStateEncoder

        self._rclpy, self._type = _rclpy, JointState
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('bench_probe', context=self.context,
                                      start_parameter_services=False, enable_rosout=False)
        sensor, stream = _qos()
        self.publishers = {name: self.node.create_publisher(
            JointState, f'/{name}/joint_states', stream) for name in names}
        self.subscriptions = {name: self.node.create_subscription(
            JointState, f'/{name}/effort_commands', lambda _: None, sensor, raw=True)
            for name in names}
        self.wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self.context.handle)
        self.encoder = JointStateEncoder(joints)
        self.n = len(joints)
        self.stamps = dict.fromkeys(names, 10**9)
        self.lost = dict.fromkeys(names, 0)

    def wait_matched(self, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        for name, publisher in self.publishers.items():
            while publisher.get_subscription_count() == 0 or self.subscriptions[
                    name].get_publisher_count() == 0:
                if time.monotonic() > deadline:
                    raise RuntimeError(f'{name} did not come up')
                time.sleep(0.01)

    def round_trips(self, name: str, samples: int) -> list[float]:
        """``samples`` states one at a time; each answer's latency (s)."""
        publish = self.publishers[name].publish
        handle = self.subscriptions[name].handle
        wait_set, take, encode = self.wait_set, handle.take_message, self.encoder.encode
        position, velocity = np.zeros(self.n), np.zeros(self.n)
        effort = np.full(self.n, 9.80665)
        latencies = []
        for _ in range(samples):
            stamp = self.stamps[name] = self.stamps[name] + 10**6
            expected = divmod(stamp, 10**9)
            data = encode(stamp, position, velocity, effort)
            sent = time.perf_counter()
            publish(data)
            answered = None
            while answered is None and time.perf_counter() - sent < 0.5:
                wait_set.clear_entities()
                wait_set.add_subscription(handle)
                wait_set.wait(500_000_000)
                while (taken := take(self._type, True)) is not None:
                    if STAMP.unpack_from(taken[0], 4) == expected:
                        answered = time.perf_counter()
            if answered is None:
                self.lost[name] += 1
                continue
            latencies.append(answered - sent)
            time.sleep(0.0002)
        return latencies

    def paced(self, name: str, states: int, period_s: float) -> np.ndarray:
        """``states`` states on a fixed schedule, one every ``period_s`` (absolute send
        times: a late send does not shift the ones after it), each answer waited for until
        the next send time, as a real-time loop's timer sees it; the latency of each (s),
        ``inf`` for a state not answered before the next send (a deadline miss)."""
        publish = self.publishers[name].publish
        handle = self.subscriptions[name].handle
        wait_set, take, encode = self.wait_set, handle.take_message, self.encoder.encode
        perf, sleep, unpack = time.perf_counter, time.sleep, STAMP.unpack_from
        position, velocity = np.zeros(self.n), np.zeros(self.n)
        effort = np.full(self.n, 9.80665)
        latencies = np.full(states, np.inf)
        send_at = perf() + period_s
        for k in range(states):
            stamp = self.stamps[name] = self.stamps[name] + 10**6
            expected = divmod(stamp, 10**9)
            data = encode(stamp, position, velocity, effort)
            if (early := send_at - perf()) > 0:
                sleep(early)
            sent = perf()
            publish(data)
            send_at += period_s
            while (left := send_at - perf()) > 0:
                wait_set.clear_entities()
                wait_set.add_subscription(handle)
                wait_set.wait(int(left * 1e9))
                answered = None
                while (taken := take(self._type, True)) is not None:
                    if unpack(taken[0], 4) == expected:   # an older, late answer: dropped
                        answered = perf()
                if answered is not None:
                    latencies[k] = answered - sent
                    break
        return latencies

    def close(self) -> None:
        self.node.destroy_node()
        self.context.try_shutdown()


def round_trip_table(env: dict[str, str], samples: int, blocks: int, logs: Path,
                     cpu_dma_latency: int = -1) -> None:
    """``cpu_dma_latency`` ≥ 0: every responder holds that PM QoS request (one request
    holds every CPU, so all rows run under it)."""
    from tdc_control.ros.processes import executable, ros_args
    print(f'back-to-back round trip joint_states → effort_commands (the next state sent as '
          f'soon as the answer is in, not paced): {samples} samples per responder in '
          f'{blocks} alternating blocks, one outstanding, after {WARMUP} warm-up samples, '
          + ('CPU idle states allowed (defaults)' if cpu_dma_latency < 0
             else f'cpu_dma_latency {cpu_dma_latency}'))
    latency = ['--cpu-dma-latency', str(cpu_dma_latency)]
    for n_joints, config in ((1, 'tdcim.yaml'), (6, 'tdcim_arm6.yaml')):
        joints = [f'joint{i + 1}' for i in range(n_joints)]
        responders = {
            'raw_echo': echo_command('raw', *latency),
            'executor_echo': echo_command('executor', *latency),
            'tdc_controller': [executable('tdc_controller')] + ros_args(
                [CONFIG / config], {'state_timeout': 3600.0, 'max_stamp_gap': 0.0,
                                    'cpu_dma_latency': cpu_dma_latency}),
        }
        with started(responders, env, logs):
            probe = Probe(env, list(responders), joints)
            try:
                probe.wait_matched()
                for name in responders:
                    probe.round_trips(name, WARMUP)
                    probe.lost[name] = 0
                results: dict[str, list[float]] = {name: [] for name in responders}
                per_block = max(samples // blocks, 1)
                for _ in range(blocks):
                    for name in responders:
                        results[name] += probe.round_trips(name, per_block)
            finally:
                probe.close()
        print(f'  {n_joints} joint{"s" if n_joints > 1 else ""}:')
        print(f'    {"responder":<18}{"answered":>10}{"lost":>6}{"median [µs]":>13}'
              f'{"p99 [µs]":>10}{"median/raw":>12}{"p99/raw":>9}')
        floor50, floor99 = np.percentile(results['raw_echo'], [50, 99])
        for name, values in results.items():
            p50, p99 = np.percentile(values, [50, 99])
            print(f'    {name:<18}{len(values):>10}{probe.lost[name]:>6}{p50 * 1e6:>13.0f}'
                  f'{p99 * 1e6:>10.0f}{p50 / floor50:>11.2f}×{p99 / floor99:>8.2f}×')


def load_average() -> str:
    """The host's 1, 5 and 15 min load averages (what else ran beside the bench)."""
    return ' '.join(f'{value:.2f}' for value in os.getloadavg())


def percentiles_us(latencies: np.ndarray, percents: list[float]) -> list[float]:
    """Percentiles (µs) of latencies with misses as ``inf``: no interpolation, so a
    percentile that falls among the misses is ``inf`` (reported as "> L")."""
    return [float(v) * 1e6 for v in np.percentile(latencies, percents, method='inverted_cdf')]


def paced_table(env: dict[str, str], states: int, rounds: int, periods_s: list[float],
                joint_counts: list[int], busy_poll_s: float, logs: Path) -> None:
    """The paced rows: for each joint count and period, the raw echo and the controller
    (and, ``busy_poll_s`` > 0, each busy-polling that long after every answer) answer
    ``states`` states each, in ``rounds`` alternating rounds; all at host defaults (no
    priority, no affinity, CPU idle states allowed)."""
    from tdc_control.ros.processes import executable, ros_args
    print(f'paced round trip (one state every L on a fixed schedule, each answer awaited '
          f'until the next send; {states} states per row in {rounds} alternating rounds, '
          f'after {WARMUP} warm-up states; host defaults); load average {load_average()}')
    per_round = max(states // rounds, 1)
    for n_joints in joint_counts:
        config = CONFIG / ('tdcim.yaml' if n_joints == 1 else 'tdcim_arm6.yaml')
        joints = [f'joint{i + 1}' for i in range(n_joints)]

        def controller(busy: float) -> list[str]:
            busy_poll = {'realtime.busy_poll': busy} if busy else {}
            return [executable('tdc_controller')] + ros_args(
                [config], {'state_timeout': 3600.0, 'max_stamp_gap': 0.0, **busy_poll})
        responders = {'raw_echo': echo_command('raw'), 'tdc_controller': controller(0.0)}
        if busy_poll_s > 0:
            responders['raw_echo_busy'] = echo_command('raw', '--busy-poll', str(busy_poll_s))
            responders['tdc_controller_busy'] = controller(busy_poll_s)
        with started(responders, env, logs):
            probe = Probe(env, list(responders), joints)
            try:
                probe.wait_matched()
                for period in periods_s:
                    for name in responders:
                        probe.paced(name, WARMUP, period)
                    results: dict[str, list[np.ndarray]] = {name: [] for name in responders}
                    for _ in range(rounds):
                        for name in responders:
                            results[name].append(probe.paced(name, per_round, period))
                    paced_rows(n_joints, period, results)
            finally:
                probe.close()
    print(f'  load average after: {load_average()}')


def paced_rows(n_joints: int, period_s: float, results: dict[str, list[np.ndarray]]) -> None:
    """Print one (joints, L) block: the percentiles over all rounds, the range of the
    round medians, and the ratios to the default-settings echo of the same run."""
    print(f'  {n_joints} joint{"s" if n_joints > 1 else ""}, L = {period_s * 1e3:g} ms '
          f'(busy rows: busy poll after each answer; "> L": a percentile among the misses)')
    print(f'    {"responder":<21}{"states":>7}{"answered":>10}{"median":>9}{"p99":>8}'
          f'{"p99.9":>8}  {"round medians":<15}{"median/echo":>12}{"misses/echo":>12}')
    floor = np.concatenate(results['raw_echo'])
    floor_median = percentiles_us(floor, [50])[0]
    floor_misses = int(np.isinf(floor).sum())
    for name, chunks in results.items():
        values = np.concatenate(chunks)
        misses = int(np.isinf(values).sum())
        p50, p99, p999 = percentiles_us(values, [50, 99, 99.9])
        medians = [percentiles_us(chunk, [50])[0] for chunk in chunks]
        cells = ''.join(f'{v:>8.0f}' if np.isfinite(v) else f'{"> L":>8}'
                        for v in (p99, p999))
        ratio = (f'{misses / floor_misses:>11.2f}×' if floor_misses
                 else f'{misses:>6} vs 0' if misses else f'{"0 vs 0":>12}')
        low, high = (f'{v:.0f}' if np.isfinite(v) else '> L' for v in (min(medians),
                                                                        max(medians)))
        print(f'    {name:<21}{len(values):>7}{100 * (1 - misses / len(values)):>9.2f}%'
              f'{p50:>9.0f}{cells}  {low:>5}–{high:<8}'
              f'{p50 / floor_median:>11.2f}×{ratio}')


def lockstep_rate(env: dict[str, str], seconds: float, logs: Path,
                  plant_settings: dict[str, object], controller_settings: dict[str, object]
                  ) -> float:
    """Periods per second of a lockstep run (plant log: 'lockstep: starting' → 'done')."""
    from tdc_control.ros.processes import executable, ros_args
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
    """The lockstep rows in alternating rounds, each round with the bound 1/(raw echo RTT)
    measured by a raw echo that runs (idle but for the probe) beside them."""
    print(f'lockstep (tdc_plant_sim + tdc_controller, {seconds:g} s simulated), {rounds} '
          'rounds alternating: periods/s (target ≥ 2500)')
    rates: dict[str, list[float]] = {name: [] for name, _, _ in LOCKSTEP_SETTINGS}
    bounds: list[float] = []
    with started({'bound_echo': echo_command('raw')}, env, logs):
        probe = Probe(env, ['bound_echo'], ['joint1'])
        try:
            probe.wait_matched()
            probe.round_trips('bound_echo', WARMUP)
            for _ in range(rounds):
                for name, plant, controller in LOCKSTEP_SETTINGS:
                    rates[name].append(lockstep_rate(env, seconds, logs, plant, controller))
                bounds.append(1.0 / float(np.median(probe.round_trips('bound_echo', 500))))
        finally:
            probe.close()
    for name, values in rates.items():
        print(f'  {name:<22} median {np.median(values):>6.0f}   rounds '
              + ' '.join(f'{v:.0f}' for v in values))
    print(f'  {"bound 1/(2·one-way hop)":<22} median {np.median(bounds):>6.0f}   rounds '
          + ' '.join(f'{v:.0f}' for v in bounds) + '   (1 / raw-echo RTT median, same run)')


def steal_ticks() -> int:
    """CPU time stolen by the hypervisor so far, all CPUs (clock ticks, /proc/stat)."""
    with open('/proc/stat') as stat:
        fields = stat.readline().split()
    return int(fields[8]) if fields[0] == 'cpu' and len(fields) > 8 else 0


def realtime_round(env: dict[str, str], responder: list[str], seconds: float, logs: Path,
                   plant_settings: dict[str, object]) -> dict[str, float]:
    """One real-time run of the plant answered by ``responder``: answered fraction,
    plant timing percentiles (µs), stolen ticks."""
    from tdc_control.ros.processes import executable, ros_args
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
    from tdc_control.ros.processes import executable, ros_args
    echo = echo_command('raw', *settings_arguments(**CONTROLLER_RT))

    def controller(settings: dict[str, object]) -> list[str]:
        return [executable('tdc_controller')] + ros_args(
            [CONFIG / 'tdcim.yaml'], {'m_bar': [0.3], **CONTROLLER_RT, **settings})
    rows = {
        'raw echo': (echo, PLANT_RT),
        'tdc_controller': (controller({}), PLANT_RT),
        'raw echo, no idle': (echo + ['--cpu-dma-latency', '0'], {**PLANT_RT, **NO_IDLE}),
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--samples', type=int, default=2000,
                        help='round trips per responder and joint count')
    parser.add_argument('--blocks', type=int, default=10,
                        help='alternating blocks the samples are split into')
    parser.add_argument('--lockstep-seconds', type=float, default=3.0)
    parser.add_argument('--lockstep-rounds', type=int, default=3)
    parser.add_argument('--realtime-rounds', type=int, default=3)
    parser.add_argument('--realtime-seconds', type=float, default=5.0)
    parser.add_argument('--only', choices=('paced', 'round_trip', 'lockstep', 'realtime'),
                        help='run one part only')
    parser.add_argument('--paced-only', action='store_true', help='= --only paced')
    parser.add_argument('--states', type=int, default=3000,
                        help='paced: states per responder, joint count and L')
    parser.add_argument('--paced-rounds', type=int, default=6,
                        help='paced: alternating rounds the states are split into')
    parser.add_argument('--periods-ms', default='1,0.5', help='paced: the periods L (ms)')
    parser.add_argument('--joints', default='1,6', help='paced: the joint counts (1, 6)')
    parser.add_argument('--busy-poll', type=float, default=0.001,
                        help='paced: the busy-poll rows (realtime.busy_poll, s; 0: none)')
    parser.add_argument('--round-trip-cpu-dma-latency', type=int, default=0,
                        help='the round trip table again with every responder holding this '
                        'cpu_dma_latency request (default 0: no CPU idle states; -1: not)')
    args = parser.parse_args()
    from tdc_control.ros.processes import private_domain

    base = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    only = 'paced' if args.paced_only else args.only
    parts = [only] if only else ['paced', 'round_trip', 'lockstep', 'realtime']
    with private_domain(base) as env, tempfile.TemporaryDirectory() as tmp:
        logs = Path(tmp)
        if 'paced' in parts:
            paced_table(env, args.states, args.paced_rounds,
                        [float(v) * 1e-3 for v in args.periods_ms.split(',')],
                        [int(v) for v in args.joints.split(',')], args.busy_poll, logs)
        if 'round_trip' in parts:
            round_trip_table(env, args.samples, args.blocks, logs)
            if args.round_trip_cpu_dma_latency >= 0:
                round_trip_table(env, args.samples, args.blocks, logs,
                                 args.round_trip_cpu_dma_latency)
        if 'lockstep' in parts:
            lockstep_table(env, args.lockstep_rounds, args.lockstep_seconds, logs)
        if 'realtime' in parts:
            realtime_table(env, args.realtime_rounds, args.realtime_seconds, logs)
    return 0


if __name__ == '__main__':
    sys.exit(main())
