"""What the control loop counts: tick outcomes, rejections by kind, faults and timings
(:class:`TickCounters`), and the running tracking error and effort (:class:`TrackingStats`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tdc_control.metrics.moments import LatencyHistogram, RunningMoments


class TrackingStats:
    """Tracking since the run started (or the last reset): a run explained by /diagnostics
    alone, without recording the 1 kHz topics."""

    def __init__(self) -> None:
        self.ticks = 0
        self.sum_sq: np.ndarray | None = None
        self.max_error: np.ndarray | None = None
        self.max_step = 0.0
        self._last_effort: np.ndarray | None = None

    def add(self, error: np.ndarray, effort: np.ndarray) -> None:
        self.ticks += 1
        if self.sum_sq is None or self.max_error is None:
            self.sum_sq, self.max_error = error * error, np.abs(error)
        else:
            self.sum_sq = self.sum_sq + error * error
            self.max_error = np.maximum(self.max_error, np.abs(error))
        if self._last_effort is not None:
            self.max_step = max(self.max_step, float(np.abs(effort - self._last_effort).max()))
        self._last_effort = effort

    def values(self) -> dict[str, str]:
        if self.sum_sq is None or self.max_error is None:
            return {}
        rms = np.sqrt(self.sum_sq / self.ticks)
        return {'run_ticks': str(self.ticks),
                'run_rms_error_rad': ', '.join(f'{v:.9g}' for v in rms),
                'run_max_error_rad': ', '.join(f'{v:.9g}' for v in self.max_error),
                'run_max_effort_step': f'{self.max_step:.9g}'}


@dataclass
class TickCounters:
    """Counters and timing windows for /diagnostics."""

    ticks: int = 0
    repeats: int = 0
    saturated: int = 0
    resets: int = 0
    skipped: int = 0
    configs_applied: int = 0
    activations: int = 0             # resumes after ControlLoop.activate (a pause)
    samples: int = 0                 # every tick() call
    rejected: dict[str, int] = field(default_factory=dict)
    errors: dict[str, int] = field(default_factory=dict)   # exceptions in a tick, by kind
    faults: dict[str, int] = field(default_factory=dict)
    reference: dict[str, int] = field(default_factory=dict)
    # non-finite samples by the field that rejected them (tdc_control.loop.sample_rules)
    non_finite: dict[str, int] = field(default_factory=dict)
    # timing of the ticks since the last report: O(1) per tick, nothing to copy and sort
    # when /diagnostics is built
    compute: LatencyHistogram = field(default_factory=LatencyHistogram)
    periods: RunningMoments = field(default_factory=RunningMoments)
    run: TrackingStats = field(default_factory=TrackingStats)

    @staticmethod
    def bump(table: dict[str, int], key: str) -> None:
        table[key] = table.get(key, 0) + 1
