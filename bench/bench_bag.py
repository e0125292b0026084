"""Benchmark of the bag recorder: throughput without loss, CPU per 1000 messages,
beside the ``mcap`` library's raw writer speed measured in the same run.

1. Raw writer: ``mcap.writer.Writer`` (zstd chunks) alone, writing the same JointState CDR
   payloads to a file as fast as it can; then the same through our ``BagWriter`` (schema,
   channel metadata, counts, periodic flush+fsync).
2. Recorder: ``tdc bag record`` and a publisher of the live run's three topics, both
   separate processes on a private ROS domain, at increasing tick rates (3 messages per
   tick) for a few seconds each. A rate counts as sustained when the recorder received every
   message published and saw no gap in the publication sequence numbers. CPU is the
   recorder's user+system time (from /proc) while the publisher ran, per 1000 messages.

    .venv/bin/python bench/bench_bag.py [--quick]
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src'))
sys.path.insert(0, str(ROOT / 'test'))      # the recorder's load tooling lives with the tests

from support.live_load import (  # noqa: E402
    TOPICS,
    kill,
    start_publisher,
    start_recorder,
    stop,
    wait_recording,
)

from tdc_control.bag.writer import BagWriter  # noqa: E402


def payloads(n: int) -> list[bytes]:
    import numpy as np

    from tdc_control.bag.cdr import serialize, typestore
    types = typestore('sensor_msgs/msg/JointState').types
    time_t, header_t = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    js = types['sensor_msgs/msg/JointState']
    return [serialize(js(header_t(time_t(k // 1000, k % 1000 * 10**6), ''), ['joint1'],
                         np.array([k * 1e-3]), np.array([1.0]), np.array([0.5 * k])))
            for k in range(n)]


def raw_mcap_rate(data: list[bytes], directory: Path) -> float:
    from mcap.writer import CompressionType, Writer
    start = time.perf_counter()
    with open(directory / 'raw.mcap', 'wb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start('ros2', 'bench')
        schema = writer.register_schema('sensor_msgs/msg/JointState', 'ros2msg', b'')
        channel = writer.register_channel('/joint_states', 'cdr', schema)
        for k, payload in enumerate(data):
            writer.add_message(channel, k * 10**6, payload, k * 10**6)
        writer.finish()
    return len(data) / (time.perf_counter() - start)


def bag_writer_rate(data: list[bytes], directory: Path) -> float:
    start = time.perf_counter()
    with BagWriter(directory / 'bag') as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for k, payload in enumerate(data):
            writer.write('/joint_states', payload, k * 10**6)
    return len(data) / (time.perf_counter() - start)


def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def recorder_run(env: dict[str, str], directory: Path, rate: float, seconds: float
                 ) -> tuple[int, int, bool, float, float]:
    """(published, received, no gaps, CPU s per 1000 messages, achieved msgs/s)."""
    count = int(rate * seconds)
    bag = directory / f'rec_{int(rate)}'
    recorder = start_recorder(env, bag, *TOPICS)
    publisher = None
    try:
        publisher = start_publisher(env, rate, count)
        wait_recording(recorder, TOPICS)
        assert publisher.stdout is not None
        publisher.stdout.readline()                         # "matched"
        cpu0, t0 = cpu_seconds(recorder.pid), time.monotonic()
        publisher.stdout.readline()                         # "published N"
        elapsed = time.monotonic() - t0
        time.sleep(0.5)
        cpu1 = cpu_seconds(recorder.pid)
        publisher.communicate(timeout=30)
        out, _ = stop(recorder, signal.SIGINT)
    finally:
        kill(recorder, *([publisher] if publisher else []))
    received = sum(int(line.split(': ')[1].split()[0]) for line in out.splitlines()
                   if line.startswith('/') and 'messages, lost' in line)
    no_gaps = all(line.endswith('lost 0') for line in out.splitlines()
                  if 'messages, lost' in line)
    total = 3 * count
    return total, received, no_gaps, (cpu1 - cpu0) / (received / 1000), total / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer messages, fewer rates')
    args = parser.parse_args()
    n = 30_000 if args.quick else 100_000
    data = payloads(n)
    env = dict(os.environ)
    env.update({'ROS_DOMAIN_ID': str(101 + os.getpid() % 30),
                'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp', 'PYTHONUNBUFFERED': '1'})
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        raw = raw_mcap_rate(data, directory)
        ours = bag_writer_rate(data, directory)
        print(f'mcap raw writer (zstd)      : {raw:10.0f} msgs/s  ({n} JointState messages)')
        print(f'BagWriter (rosbag2 layout)  : {ours:10.0f} msgs/s  = {ours / raw:.2f} × raw')
        best = 0.0
        rates = (1000.0, 3000.0) if args.quick else (1000.0, 2000.0, 3000.0, 5000.0, 8000.0)
        for rate in rates:
            total, received, no_gaps, cpu_per_k, achieved = recorder_run(
                env, directory, rate, 3.0 if args.quick else 5.0)
            ok = received == total and no_gaps
            if ok:
                best = max(best, achieved)
            print(f'recorder, 3 topics × {rate:5.0f} Hz: published {total}, received '
                  f'{received}, {"no loss" if ok else "LOSS"}; achieved {achieved:7.0f} '
                  f'msgs/s; CPU {cpu_per_k * 1e3:6.1f} ms per 1000 messages')
        print(f'recorder sustained without loss: {best:.0f} msgs/s = {best / raw:.3f} × the '
              f'raw mcap writer (the publisher, a Python process, may be the limit)')


if __name__ == '__main__':
    main()
