"""Running statistics of a stream without storing it: a latency histogram with
percentiles, and running mean and variance.
"""

from __future__ import annotations

import math

import numpy as np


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
