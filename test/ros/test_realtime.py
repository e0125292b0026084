"""The real-time settings (thread priority, affinity, PM QoS CPU latency) and timing
statistics, without DDS."""

from __future__ import annotations

import math
import os
import struct
import threading
from pathlib import Path

import numpy as np
import pytest

from tdc_control.metrics.moments import LatencyHistogram, RunningMoments
from tdc_control.ros.realtime import (
    CPU_DMA_LATENCY_DEVICE,
    CpuLatencyRequest,
    reception_threads,
    set_cpu_affinity,
    set_reception_priority,
)


class Logger:
    def __init__(self) -> None:
        self.warnings: list[str] = []

    def warning(self, text: str) -> None:
        self.warnings.append(text)


def test_latency_request_writes_the_s32_and_holds_the_file_until_closed(tmp_path: Path
                                                                        ) -> None:
    device = tmp_path / 'cpu_dma_latency'
    device.touch()
    logger = Logger()
    request = CpuLatencyRequest(25, logger, device=str(device))
    assert request.active and not logger.warnings
    assert struct.unpack('=i', device.read_bytes()) == (25,)
    request.close()
    request.close()                                  # idempotent
    assert not request.active


def test_latency_request_minus_one_asks_nothing(tmp_path: Path) -> None:
    device = tmp_path / 'cpu_dma_latency'
    request = CpuLatencyRequest(-1, Logger(), device=str(device))
    assert not request.active and not device.exists()


def test_latency_request_without_the_device_warns_with_the_value(tmp_path: Path) -> None:
    logger = Logger()
    request = CpuLatencyRequest(0, logger, device=str(tmp_path / 'missing' / 'device'))
    assert not request.active
    assert len(logger.warnings) == 1 and 'cpu_dma_latency: 0 µs not applied' in \
        logger.warnings[0]


def test_latency_request_on_this_host() -> None:
    """On the real device the kernel's effective value is the smallest request held, and
    closing withdraws it. Without write access (not root) the request must say so."""
    logger = Logger()
    request = CpuLatencyRequest(3, logger)
    try:
        if os.access(CPU_DMA_LATENCY_DEVICE, os.W_OK):
            assert request.active, logger.warnings
            with open(CPU_DMA_LATENCY_DEVICE, 'rb') as device:
                assert struct.unpack('=i', device.read(4))[0] <= 3
        else:
            assert not request.active and logger.warnings
    finally:
        request.close()


def test_cpu_affinity_of_an_unknown_core_warns_and_changes_nothing() -> None:
    before = os.sched_getaffinity(0)
    logger = Logger()
    set_cpu_affinity([4096], logger)
    assert os.sched_getaffinity(0) == before
    assert logger.warnings and '[4096] not applied' in logger.warnings[0]


def test_reception_threads_get_the_tick_priority_and_no_other_thread_does() -> None:
    """A thread named as Fast DDS names its shared-memory receiver is found and made
    SCHED_FIFO (or, without the privilege, a warning says so); this thread is not."""
    named, release = threading.Event(), threading.Event()
    tid: list[int] = []

    def receiver() -> None:
        tid.append(threading.get_native_id())
        with open(f'/proc/self/task/{tid[0]}/comm', 'w') as comm:
            comm.write('dds.shm.7411')
        named.set()
        release.wait(10.0)
    thread = threading.Thread(target=receiver, daemon=True)
    thread.start()
    try:
        assert named.wait(10.0)
        # the middleware's own receivers too, where earlier tests started DDS in this process
        found = reception_threads()
        assert tid[0] in found and threading.get_native_id() not in found
        logger = Logger()
        set_reception_priority(7, logger)
        if logger.warnings:                              # no CAP_SYS_NICE here
            assert 'not applied' in logger.warnings[0]
            assert os.sched_getscheduler(tid[0]) == os.SCHED_OTHER
        else:
            assert os.sched_getscheduler(tid[0]) == os.SCHED_FIFO
            assert os.sched_getparam(tid[0]).sched_priority == 7
        assert os.sched_getscheduler(threading.get_native_id()) == os.SCHED_OTHER
        before = os.sched_getscheduler(tid[0])
        set_reception_priority(0, logger)                # 0: left as they are
        assert os.sched_getscheduler(tid[0]) == before
    finally:
        release.set()
        thread.join(10.0)


def test_latency_histogram_percentiles_agree_with_numpy_to_one_bin() -> None:
    rng = np.random.default_rng(3)
    samples = rng.lognormal(mean=np.log(400e-6), sigma=0.5, size=20000)
    histogram = LatencyHistogram()
    for value in samples:
        histogram.add(float(value))
    for percent in (50.0, 90.0, 99.0, 99.9):
        # the upper edge of the bin holding the percentile: at least p % of the samples
        # lie at or below it, fewer than p % below the bin
        value = histogram.percentile_s(percent)
        wanted = percent / 100.0 * samples.size - 1e-6        # a count, up to rounding
        assert np.count_nonzero(samples <= value) >= wanted
        assert np.count_nonzero(samples < value - LatencyHistogram.BIN_S) < wanted
    assert histogram.max_s == samples.max() and histogram.total == samples.size
    summary = histogram.summary_us('answer')
    assert set(summary) == {'answer_p50_us', 'answer_p99_us', 'answer_max_us'}
    assert abs(float(summary['answer_p99_us']) - np.percentile(samples, 99) * 1e6) <= 1.5


def test_latency_histogram_clamps_outliers_reports_the_true_max_and_resets() -> None:
    histogram = LatencyHistogram(max_s=0.001)
    for value in (-5e-6, 2e-4, 0.5):
        histogram.add(value)
    assert histogram.counts[0] == 1 and histogram.counts[-1] == 1
    assert histogram.percentile_s(100.0) == 0.5           # beyond the range: the maximum
    assert histogram.percentile_s(50.0) == pytest.approx(2.01e-4)
    histogram.reset()
    assert histogram.total == 0 and math.isnan(histogram.percentile_s(50.0))
    assert histogram.summary_us('x') == {}
    with pytest.raises(ValueError, match='max_s: 0'):
        LatencyHistogram(max_s=0)


def test_running_moments_match_numpy() -> None:
    values = np.random.default_rng(4).normal(1e-3, 5e-5, size=5000)
    moments = RunningMoments()
    assert moments.std == 0.0
    for value in values:
        moments.add(float(value))
    assert moments.count == values.size
    assert moments.mean == pytest.approx(values.mean(), rel=1e-12)
    assert moments.std == pytest.approx(values.std(), rel=1e-9)
    moments.reset()
    assert moments.count == 0 and moments.mean == 0.0
