"""The controller's tick in one process, on a hot CPU and on one that was idle.

``tdc_controller``'s joint_states callback (raw CDR in, law, command out, controller_state)
is called with ready serialized states, 1 and 6 joints: back to back, and with a sleep of
``--pause-us`` before each call (what a 1 kHz loop does between samples), each with and
without a ``cpu_dma_latency`` 0 request held (no CPU idle states; needs privileges). The
baseline, measured alongside in the same way, is what the raw-CDR echo of
``bench_ros_loop.py`` does per sample: publish the bytes it took.

Each row also splits the callback into its stages (decode, the loop's tick, the command
out, what follows it), timed the same way on the next samples.

Why: over DDS the controller costs more than the echo by far more than its tick measured
back to back; on this VM a CPU woken from idle runs Python work several times slower, and
the echo, which does almost none, hardly pays that.

Usage: ``.venv/bin/python bench/bench_tick.py [--calls 3000] [--pause-us 300]``
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
CONFIGS = {1: 'tdcim.yaml', 6: 'tdcim_arm6.yaml'}


def median_us(call: Callable[[bytes], None], data: list[bytes], pause_s: float) -> float:
    times = []
    perf, sleep = time.perf_counter, time.sleep
    for item in data:
        if pause_s:
            sleep(pause_s)
        started = perf()
        call(item)
        times.append(perf() - started)
    return float(np.median(times)) * 1e6


def stage_medians_us(node: Any, data: list[bytes], pause_s: float) -> list[float]:
    """Median µs of the callback's stages per sample, as ``_on_joint_states`` runs them:
    decode, the loop's tick, the command out, then what follows it (controller_state and
    the run statistics)."""
    perf, sleep = time.perf_counter, time.sleep
    times: list[list[float]] = [[], [], [], []]
    for item in data:
        if pause_s:
            sleep(pause_s)
        t0 = perf()
        sample = node._samples.read(item)
        t1 = perf()
        result = node.loop.tick(sample)
        t2 = perf()
        node._out.command(sample.stamp_ns, result.effort)
        t3 = perf()
        node._out.since_state = node._out.state_every - 1   # controller_state every time
        node._out.tick(sample, result.effort, node.loop)
        node.loop.record_tick()
        t4 = perf()
        for stage, seconds in zip(times, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            stage.append(seconds)
    return [float(np.median(stage)) * 1e6 for stage in times]


def states(n: int, count: int) -> list[bytes]:
    from tdc_control.ros.raw_cdr.encode import JointStateEncoder
    encoder = JointStateEncoder([f'joint{i + 1}' for i in range(n)])
    zeros, effort = np.zeros(n), np.full(n, 9.80665)
    return [encoder.encode(10**9 + k * 10**6, zeros + 1e-5 * k, zeros, effort)
            for k in range(count)]


def hold_no_idle() -> int | None:
    """A cpu_dma_latency 0 request (the fd to keep open), or None without privileges."""
    try:
        fd = os.open('/dev/cpu_dma_latency', os.O_WRONLY)
    except OSError:
        return None
    os.write(fd, struct.pack('i', 0))
    return fd


def main() -> int:
    sys.path.insert(0, str(REPO / 'src'))
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--calls', type=int, default=3000, help='calls per row')
    parser.add_argument('--pause-us', type=float, default=300.0)
    args = parser.parse_args()
    import rclpy
    from sensor_msgs.msg import JointState

    from tdc_control.ros.controller_node import ControllerNode
    from tdc_control.ros.processes import private_domain, ros_args

    pause = args.pause_us * 1e-6
    print(f'controller tick in-process: median of {args.calls} calls per row; "idle": a '
          f'{args.pause_us:g} µs sleep before each call')
    print(f'  {"joints":<7}{"CPU":<16}{"echo [µs]":>10}{"tick [µs]":>11}{"tick/echo":>11}'
          f'{"tick/hot tick":>15}   stages [µs]: decode, tick, command, after it')
    base = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    with private_domain(base) as env:
        os.environ.update(env)                  # this process's nodes: that domain
        for n, config in CONFIGS.items():
            rclpy.init(args=['bench_tick'] + ros_args(
                [REPO / 'config' / config], {'state_timeout': 3600.0, 'max_stamp_gap': 0.0}))
            node = ControllerNode()
            echo = node.create_publisher(JointState, 'bench_echo', 10)
            try:
                data = states(n, 7 * args.calls + 500)
                for item in data[:500]:                           # warm-up
                    node._on_joint_states(item)
                rows = iter(range(500, len(data), args.calls))
                hot = None
                for idle, no_idle in ((False, False), (True, False), (True, True)):
                    fd = hold_no_idle() if no_idle else None
                    if no_idle and fd is None:
                        print(f'  {n:<7}idle, no idle   (no privileges for /dev/'
                              'cpu_dma_latency: not measured)')
                        continue
                    try:
                        start = next(rows)
                        chunk = data[start:start + args.calls]
                        wait = pause if idle else 0.0
                        echo_us = median_us(echo.publish, chunk, wait)
                        tick_us = median_us(node._on_joint_states, chunk, wait)
                        start = next(rows)
                        stages = stage_medians_us(node, data[start:start + args.calls], wait)
                    finally:
                        if fd is not None:
                            os.close(fd)
                    hot = tick_us if hot is None else hot
                    label = ('idle, no idle' if no_idle else 'idle') if idle else 'hot'
                    print(f'  {n:<7}{label:<16}{echo_us:>10.1f}{tick_us:>11.1f}'
                          f'{tick_us / echo_us:>10.1f}×{tick_us / hot:>14.2f}×   '
                          + ', '.join(f'{v:.1f}' for v in stages))
            finally:
                node.close()
                node.destroy_node()
                rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
