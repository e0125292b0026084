"""Real-time settings of a node's process, as a real-time host gives its control loop.

Three read-only parameters that both nodes take, each a standard Linux mechanism:

- ``thread_priority``: SCHED_FIFO for the per-tick threads, as ros2_control gives its
  update loop, and for the middleware's reception threads, which hand each message to
  them (:func:`set_reception_priority`);
- ``cpu_affinity``: the cores every thread of the process runs on, as ros2_control's
  ``cpu_affinity``;
- ``cpu_dma_latency``: a PM QoS request on ``/dev/cpu_dma_latency`` held while the node
  runs, as cyclictest holds one while it measures. With 0 the CPUs never enter an idle
  state, so a thread woken by a message or a timer starts without the idle-exit delay
  (on a VM: the halt and the hypervisor's round trip), at the price of idle CPUs polling.

A fourth, ``realtime.busy_poll`` (:data:`BUSY_POLL_SPEC`), needs none: the controller's
input thread polls for the next state for that long after each command instead of
sleeping, trading one core for the wake-up from idle.

Each of the three needs privileges (CAP_SYS_NICE, write access to the device); without
them the node logs a warning and runs with normal scheduling: a setting that is not
applied is said, never silently assumed. :class:`LatencyHistogram` and
:class:`RunningMoments` are the timing statistics such a loop reports. ROS-free: the
logger is anything with ``warning``.
"""

from __future__ import annotations

import gc
import math
import os
import struct
from collections.abc import Sequence
from typing import Any, BinaryIO

import numpy as np

from tdc_control.params import ParamSpec

CPU_DMA_LATENCY_DEVICE = '/dev/cpu_dma_latency'

THREAD_PRIORITY_SPEC = ParamSpec(
    'thread_priority', 0, 'integer',
    'SCHED_FIFO priority (1–99) of the per-tick threads, as ros2_control gives its update '
    'loop; 0: the normal scheduler. Needs CAP_SYS_NICE (or root); without it a warning.',
    min_value=0, max_value=99, read_only=True)

CPU_AFFINITY_SPEC = ParamSpec(
    'cpu_affinity', [], 'integer_array',
    "CPU cores this node runs on (all its threads, DDS ones included), as ros2_control's "
    'cpu_affinity; empty: any core. Keeps a real-time loop off the cores of its peers.',
    read_only=True)

CPU_DMA_LATENCY_SPEC = ParamSpec(
    'cpu_dma_latency', -1, 'integer',
    "PM QoS limit (µs) on the CPUs' wake-up latency, held through /dev/cpu_dma_latency "
    'while the node runs (as cyclictest does): 0 keeps the CPUs out of idle states, so a '
    'message or timer wakes its thread without the idle-exit delay; -1: leave it alone. '
    'Needs write access to the device (root); without it a warning.',
    min_value=-1, max_value=2_000_000_000, read_only=True)

REALTIME_SPECS: tuple[ParamSpec, ...] = (THREAD_PRIORITY_SPEC, CPU_AFFINITY_SPEC,
                                         CPU_DMA_LATENCY_SPEC)

BUSY_POLL_SPEC = ParamSpec(
    'realtime.busy_poll', 0.0, 'double',
    'After each command the input thread polls for the next state without sleeping for up '
    'to this long (s), or until the state comes, so its core never idles (and never pays '
    'the idle-exit delay) between states. Costs one core: the thread spins at 100 % for '
    'that long after every command (busy_poll ≥ the period: the whole time). 0: wait '
    'sleeping (the default).', ge=0.0, le=1.0, read_only=True)


def set_thread_priority(priority: int, logger: Any) -> None:
    """Give the calling thread SCHED_FIFO ``priority`` (0: leave it alone)."""
    if priority <= 0:
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        logger.warning(f'thread_priority: {priority} not applied ({exc}); normal scheduling')


def set_cpu_affinity(cpus: Sequence[int], logger: Any) -> None:
    """Pin every thread of this process to ``cpus`` (empty: leave them alone)."""
    if not cpus:
        return
    try:
        for task in os.listdir('/proc/self/task'):
            os.sched_setaffinity(int(task), set(cpus))
    except (OSError, ValueError) as exc:
        logger.warning(f'cpu_affinity: {list(cpus)} not applied ({exc})')


# The middleware's reception threads, by name (/proc/self/task/*/comm): Fast DDS's
# shared-memory and UDP receivers (``dds.shm.<port>``, ``dds.udp.<port>``), Cyclone DDS's
# (``recv``, ``recvUC``, ``recvMC``).
RECEPTION_THREAD_PREFIXES = ('dds.shm.', 'dds.udp.', 'recv')


def reception_threads() -> list[int]:
    """Thread ids of this process's middleware reception threads."""
    found = []
    for task in os.listdir('/proc/self/task'):
        try:
            with open(f'/proc/self/task/{task}/comm') as comm:
                name = comm.read().strip()
        except OSError:
            continue                        # a thread that just ended
        if name.startswith(RECEPTION_THREAD_PREFIXES):
            found.append(int(task))
    return found


def set_reception_priority(priority: int, logger: Any) -> None:
    """SCHED_FIFO ``priority`` for the middleware's reception threads (0: leave them).

    They take each message off the transport and wake the per-tick thread's wait set, so
    they are on the tick path: left at the normal priority, any busy process on the core
    (a recorder, a collector, a build) delays every message by its time slice, however
    high the per-tick thread's own priority."""
    if priority <= 0:
        return
    threads = reception_threads()
    try:
        for task in threads:
            os.sched_setscheduler(task, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        logger.warning(f"thread_priority: {priority} not applied to the middleware's "
                       f'reception threads ({exc}); normal scheduling')


def apply_process_settings(params: Any, logger: Any) -> CpuLatencyRequest:
    """The process-wide settings of a node, once all its threads exist: pin them to
    ``cpu_affinity``, give the middleware's reception threads ``thread_priority``
    (:func:`set_reception_priority`) and hold the ``cpu_dma_latency`` request, returned
    for ``close()``. (``thread_priority`` is per thread: each per-tick thread sets its
    own.)"""
    set_cpu_affinity(params['cpu_affinity'], logger)
    set_reception_priority(int(params['thread_priority']), logger)
    return CpuLatencyRequest(params['cpu_dma_latency'], logger)


def freeze_heap() -> None:
    """Collect once and move every object alive now to the collector's permanent
    generation (``gc.freeze``): called when start-up is done, so a full collection during
    the run does not traverse what start-up built (the imports, the node, the model)."""
    gc.collect()
    gc.freeze()


class CpuLatencyRequest:
    """A PM QoS CPU latency request: in force while this object's file is open.

    The kernel takes the smallest value over all open requests and drops a request when
    its file is closed (also when the process dies), so nothing outlives the node.
    ``microseconds < 0``: no request. The value is written as the binary s32 the device
    takes (Documentation/power/pm_qos_interface.rst).
    """

    def __init__(self, microseconds: int, logger: Any,
                 device: str = CPU_DMA_LATENCY_DEVICE) -> None:
        self.microseconds = int(microseconds)
        self._file: BinaryIO | None = None
        if self.microseconds < 0:
            return
        try:
            handle = open(device, 'wb', buffering=0)
        except OSError as exc:
            logger.warning(f'cpu_dma_latency: {self.microseconds} µs not applied ({exc}); '
                           'CPU idle states as configured by the host')
            return
        try:
            handle.write(struct.pack('=i', self.microseconds))
        except OSError as exc:
            handle.close()
            logger.warning(f'cpu_dma_latency: {self.microseconds} µs not applied ({exc})')
            return
        self._file = handle

    @property
    def active(self) -> bool:
        return self._file is not None

    def close(self) -> None:
        """Withdraw the request (idempotent)."""
        if self._file is not None:
            self._file.close()
            self._file = None


class LatencyHistogram:
    """Durations counted in 1 µs bins up to ``max_s`` (longer ones in the last bin).

    A real-time loop's timing statistic: O(1) per sample (no window to copy and sort on
    the tick path or under its lock), exact to the bin over a whole run of any length, as
    cyclictest keeps its histogram. Percentiles are the upper edge of the bin that holds
    them, so a reported p99 is never below the true one by more than 1 µs.
    """

    BIN_S = 1e-6

    def __init__(self, max_s: float = 0.02) -> None:
        if not max_s > 0.0:
            raise ValueError(f'max_s: {max_s!r} must be > 0')
        self.counts = np.zeros(int(round(max_s / self.BIN_S)) + 1, dtype=np.int64)
        self._last = len(self.counts) - 1
        self.total = 0
        self.max_s = 0.0

    def add(self, duration_s: float) -> None:
        """Count one duration (negative ones, a clock's noise, in the first bin)."""
        index = int(duration_s * 1e6)
        self.counts[0 if index < 0 else min(index, self._last)] += 1
        self.total += 1
        if duration_s > self.max_s:
            self.max_s = duration_s

    def reset(self) -> None:
        """Forget every sample (a new reporting window)."""
        self.counts.fill(0)
        self.total = 0
        self.max_s = 0.0

    def percentile_s(self, percent: float) -> float:
        """The duration below which ``percent`` % of the samples lie (NaN if none)."""
        return self._percentiles_s([percent])[0]

    def _percentiles_s(self, percents: list[float]) -> list[float]:
        if not self.total:
            return [math.nan] * len(percents)
        cumulative = np.cumsum(self.counts)
        values = []
        for percent in percents:
            rank = max(1, math.ceil(self.total * percent / 100.0))
            index = int(np.searchsorted(cumulative, rank))
            values.append(min((index + 1) * self.BIN_S, self.max_s) if index < self._last
                          else self.max_s)
        return values

    def summary_us(self, name: str) -> dict[str, str]:
        """``{name_p50_us, name_p99_us, name_max_us}`` as text, empty without samples."""
        if not self.total:
            return {}
        p50, p99 = self._percentiles_s([50.0, 99.0])
        return {f'{name}_p50_us': f'{p50 * 1e6:.4g}', f'{name}_p99_us': f'{p99 * 1e6:.4g}',
                f'{name}_max_us': f'{self.max_s * 1e6:.4g}'}


class RunningMoments:
    """Count, mean and standard deviation of a stream (Welford's update), O(1) per value."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.count = 0
        self.mean = 0.0
        self._m2 = 0.0

    def add(self, value: float) -> None:
        self.count += 1
        delta = value - self.mean
        self.mean += delta / self.count
        self._m2 += delta * (value - self.mean)

    @property
    def std(self) -> float:
        """Population standard deviation (0 for fewer than two values)."""
        return math.sqrt(self._m2 / self.count) if self.count > 1 else 0.0
