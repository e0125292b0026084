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

Each needs privileges (CAP_SYS_NICE, write access to the device); without them the node
logs a warning and runs with normal scheduling: a setting that is not applied is said,
never silently assumed. :class:`LatencyHistogram` and :class:`RunningMoments` are the
timing statistics such a loop reports. ROS-free: the logger is anything with ``warning``.
"""

from __future__ import annotations

import gc
import os
import struct
from collections.abc import Sequence
from typing import Any, BinaryIO

CPU_DMA_LATENCY_DEVICE = '/dev/cpu_dma_latency'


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
