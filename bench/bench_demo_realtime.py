"""What competes with the real-time loop of ``tdc demo --realtime`` on a small host.

``tdc_plant_sim`` (``mode: realtime``, config/arm_1dof.yaml) answered by ``tdc_controller``
(config/tdcim.yaml), both with the demo's real-time settings
(:func:`tdc_control.commands.demo_realtime.realtime_overrides`: SCHED_FIFO for the per-tick
threads, ``cpu_dma_latency`` 0, a core each where there are two), in alternating rounds of
``--seconds`` each, beside:

- ``bare``: nothing (the pair alone: what the package does);
- ``recorder + collector``: ``tdc bag record`` of the demo's topics and a collector (an
  executor-spun node taking ``~/controller_state`` and ``joint_states``, as the demo's
  live collection does), both at the normal priority: the demo as it ran before;
- ``recorder + collector, SCHED_IDLE``: the same two processes under SCHED_IDLE (they run
  only when no other task wants the core);
- ``recorder``: the recorder alone at the normal priority, the run read from its bag
  afterwards (what the demo does now: under SCHED_IDLE it was no better here, and on a
  fully loaded host it was starved before it had subscribed);
- ``recorder, SCHED_IDLE``: the same under SCHED_IDLE.

Per row: the plant's own share of states answered before its next tick and its answer
p50/p99 (its final log line), the load average and the CPU time the helpers took. Note
that SCHED_FIFO applies to the nodes' per-tick threads only: their DDS threads (which
deliver each message to the wait set) run at the normal priority and compete with the
helpers on the pinned cores.

Usage: ``.venv/bin/python bench/bench_demo_realtime.py [--rounds 2] [--seconds 3]``
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'


def collector_main() -> None:
    """The demo's live collection as a process of its own (so it can be rescheduled)."""
    sys.path.insert(0, str(REPO / 'src'))
    from tdc_control.commands.live_run import Collector
    collector = Collector(int(os.environ['ROS_DOMAIN_ID']))
    try:
        collector.spin_until(lambda: False, 3600.0)
    except KeyboardInterrupt:
        pass
    finally:
        collector.close()


def in_background(pid: int) -> None:
    """SCHED_IDLE for every thread the process ``pid`` has now (the threads it creates
    later inherit it: called right after the start). No privileges needed."""
    for task in os.listdir(f'/proc/{pid}/task'):
        os.sched_setscheduler(int(task), os.SCHED_IDLE, os.sched_param(0))


def run_round(env: dict[str, str], helpers: list[str], idle_helpers: bool, seconds: float,
              logs: Path) -> dict[str, float]:
    from tdc_control.commands.demo_realtime import realtime_overrides
    from tdc_control.commands.live_run import RECORDED_TOPICS
    from tdc_control.ros.processes import executable, ros_args
    controller_settings, plant_settings = realtime_overrides()
    processes: list[subprocess.Popen[bytes]] = []
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        for name in helpers:
            bag = logs / f'bag{time.time_ns()}'
            command = ([executable('tdc'), 'bag', 'record', '-o', str(bag), *RECORDED_TOPICS]
                       if name == 'recorder'
                       else [sys.executable, str(Path(__file__).resolve()), '--collector'])
            process = subprocess.Popen(command, env=env, stdout=open(logs / f'{name}.log', 'wb'),
                                       stderr=subprocess.STDOUT)
            if idle_helpers:
                in_background(process.pid)
            processes.append(process)
        controller = subprocess.Popen(
            [executable('tdc_controller')] + ros_args([CONFIG / 'tdcim.yaml'],
                                                      controller_settings),
            env=env, stdout=open(logs / 'controller.log', 'wb'), stderr=subprocess.STDOUT)
        processes.append(controller)
        plant = subprocess.run(
            [executable('tdc_plant_sim')] + ros_args(
                [CONFIG / 'arm_1dof.yaml'],
                {'mode': 'realtime', 'duration': seconds, **plant_settings,
                 'wait_for_subscribers': 1 + len(helpers)}),
            env=env, capture_output=True, text=True, timeout=180)
    finally:
        for process in processes:
            process.send_signal(2)
        for process in processes:
            try:
                process.wait(10.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    text = plant.stdout + plant.stderr
    done = re.search(r'answered (\d+)/(\d+)', text)
    if done is None:
        raise RuntimeError(f'real-time plant run failed: {text[-2000:]}')
    result = {'answered': int(done.group(1)) / max(int(done.group(2)), 1),
              'children_cpu_s': (after.ru_utime + after.ru_stime)
              - (before.ru_utime + before.ru_stime),
              'load': os.getloadavg()[0]}
    result.update({key: float(value) for key, value in re.findall(
        r'(answer_p50_us|answer_p99_us|tick_late_max_us) ([0-9.e+]+)', text)})
    return result


ROWS: dict[str, tuple[list[str], bool]] = {
    'bare': ([], False),
    'recorder + collector': (['recorder', 'collector'], False),
    'recorder + collector, SCHED_IDLE': (['recorder', 'collector'], True),
    'recorder': (['recorder'], False),
    'recorder, SCHED_IDLE': (['recorder'], True),
}


def main() -> int:
    if '--collector' in sys.argv:
        collector_main()
        return 0
    sys.path.insert(0, str(REPO / 'src'))
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--seconds', type=float, default=3.0)
    args = parser.parse_args()
    from tdc_control.ros.processes import private_domain
    base = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    print(f'tdc demo --realtime pair ({args.seconds:g} s per round, {args.rounds} rounds '
          f'alternating, {os.cpu_count()} CPUs, demo real-time settings); load average '
          + ' '.join(f'{v:.2f}' for v in os.getloadavg()))
    print(f'  {"round":<6}{"beside the pair":<36}{"answered":>9}{"p50 µs":>8}{"p99 µs":>8}'
          f'{"late max µs":>12}{"CPU s (all)":>12}{"load":>6}')
    results: dict[str, list[float]] = {name: [] for name in ROWS}
    with private_domain(base) as env, tempfile.TemporaryDirectory() as tmp:
        for index in range(args.rounds):
            for name, (helpers, idle_helpers) in ROWS.items():
                row = run_round(env, helpers, idle_helpers, args.seconds, Path(tmp))
                results[name].append(row['answered'])
                print(f'  {index + 1:<6}{name:<36}{100 * row["answered"]:>8.1f}%'
                      f'{row.get("answer_p50_us", float("nan")):>8.0f}'
                      f'{row.get("answer_p99_us", float("nan")):>8.0f}'
                      f'{row.get("tick_late_max_us", float("nan")):>12.0f}'
                      f'{row["children_cpu_s"]:>12.2f}{row["load"]:>6.2f}', flush=True)
    for name, values in results.items():
        print(f'  {name:<36} answered {100 * min(values):.1f}–{100 * max(values):.1f} %')
    return 0


if __name__ == '__main__':
    sys.exit(main())
