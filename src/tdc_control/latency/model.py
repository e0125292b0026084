"""Transport latency between a controller and its plant, as a pure delay line.

The command computed from the sample at t = kL reaches the plant ``latency`` seconds later
and is applied from then on (zero-order hold); until it arrives the plant keeps the previous
command. This is what the live loop does (the real-time plant node applies each command from
its arrival, piecewise within the period, and reports the period's mean applied effort), so
an offline run with a latency shows what the live loop will do; :mod:`tdc_control.
analysis` models the same thing exactly.

The latency is a constant, or drawn per command from ``uniform:LOW:HIGH``,
``normal:MEAN:STD`` (clipped at 0) or ``bag:DIR`` (the sample → application latencies of a
recorded live run, :func:`bag_delays`, resampled) with a seeded generator: the same seed, the
same run; or ``bag-sequence:DIR``, those latencies tick by tick in their recorded order (a
live loop's late commands come in bursts, which resampling breaks up; the samples its
controller skipped are skipped too); or ``ros2_control``,
exactly one period L (a stock ros2_control chain writes the command of update k at k+1).
A command that arrives after a newer one has taken effect is dropped (it is stale).
Segment boundaries are rounded to the plant's integration quantum when it has one (MuJoCo
steps whole timesteps).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.params import ConfigError, check_choice, finite_float

Array = np.ndarray


DISTRIBUTIONS = ('constant', 'uniform', 'normal', 'bag', 'bag_sequence', 'ros2_control')
# ros2_control's read → update → write: a command computed at update k is written at update
# k+1, one period after its sample (whenever the round trip is under the period)
ROS2_CONTROL = 'ros2_control'


BAG_SPECS = {'bag:': 'bag', 'bag-sequence:': 'bag_sequence'}


# bag-sequence: a tick whose command the bag does not hold never reached the plant; its delay
# is made long enough that a newer command takes effect first (a stale one is dropped)
NEVER_ARRIVED_S = 1.0


# A command this many periods late is an outage, not a transport latency (the controller's
# default max_stamp_gap, 10·L, draws the same line between late samples and a gap): the mean
# latency of a bag (check_latency, the analysis) leaves those out, a replay keeps them.
OUTAGE_PERIODS = 10


@dataclass(frozen=True)
class LatencyModel:
    """State → command latency in seconds: ``constant`` (``low_s``), ``uniform`` on
    [``low_s``, ``high_s``], ``normal`` (mean ``low_s``, standard deviation ``high_s``),
    seeded; ``bag`` (``samples_s`` resampled, seeded) or ``bag_sequence`` (``samples_s`` tick
    by tick, in the order the live run had them: its bursts of late commands kept; cycled
    if the run is longer). For both ``low_s`` is the median, ``high_s`` the maximum."""

    distribution: str = 'constant'
    low_s: float = 0.0
    high_s: float = 0.0
    seed: int = 0
    samples_s: tuple[float, ...] = ()
    source: str = ''
    outage_s: float = math.inf
    # the period L (s) the bag was recorded at (bag specs; 0: unknown)
    period_s: float = 0.0
    # bag_sequence: the ticks whose sample the live controller never answered (skipped to a
    # newer one); a replay skips them too (cycled with the sequence)
    unanswered_ticks: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        check_choice('latency distribution', self.distribution, DISTRIBUTIONS)
        low, high = finite_float('latency', self.low_s), finite_float('latency', self.high_s)
        if low < 0 or (self.distribution == 'uniform' and high < low) or high < 0:
            raise ConfigError(f'latency: {self.describe()!r}: values must be >= 0 s (uniform: '
                              'LOW <= HIGH)')

    @classmethod
    def parse(cls, text: str, seed: int = 0) -> LatencyModel:
        """``S`` (seconds), ``uniform:LOW:HIGH``, ``normal:MEAN:STD``, ``bag:DIR``,
        ``bag-sequence:DIR`` or ``ros2_control`` (exactly one period L, whatever L is)."""
        if str(text) == ROS2_CONTROL:
            return cls(ROS2_CONTROL, seed=seed)
        for prefix, distribution in BAG_SPECS.items():
            if str(text).startswith(prefix):
                # reading bags is needed only here (and imports the bag package)
                from tdc_control.latency.from_bag import bag_delay_sequence, bag_delays
                directory = str(text)[len(prefix):]
                delays = bag_delays(directory)
                _, trips, period = delays
                samples = trips
                unanswered: tuple[int, ...] = ()
                if distribution == 'bag_sequence':
                    samples, unanswered = bag_delay_sequence(directory, delays)
                return cls(distribution, float(np.median(trips)), float(trips.max()), seed,
                           tuple(float(v) for v in samples), directory,
                           OUTAGE_PERIODS * period if period > 0 else math.inf, period,
                           unanswered)
        parts = str(text).split(':')
        try:
            if len(parts) == 1:
                return cls('constant', float(parts[0]), 0.0, seed)
            if len(parts) == 3 and parts[0] in ('uniform', 'normal'):
                return cls(parts[0], float(parts[1]), float(parts[2]), seed)
        except ValueError:
            pass
        raise ConfigError(f'latency: {text!r}: expected seconds (e.g. 0.0003), '
                          'uniform:LOW:HIGH, normal:MEAN:STD, bag:DIR, bag-sequence:DIR or '
                          'ros2_control (one period)')

    @property
    def mean_s(self) -> float:
        if self.distribution == 'uniform':
            return 0.5 * (self.low_s + self.high_s)
        if self.distribution in BAG_SPECS.values():
            samples = np.asarray(self.samples_s)
            latencies = samples[samples < min(self.outage_s, NEVER_ARRIVED_S)]
            return float(np.mean(latencies if latencies.size else samples))
        return self.low_s

    def seconds(self, period_s: float) -> float:
        """The analysis' constant latency (s) at period L: :attr:`mean_s`, or L for
        ``ros2_control``."""
        return float(period_s) if self.distribution == ROS2_CONTROL else self.mean_s

    def answers(self) -> Callable[[int], bool]:
        """A function tick → whether the controller answered that tick's sample (always,
        except the ``unanswered_ticks`` of a ``bag_sequence``, cycled with it)."""
        if not self.unanswered_ticks:
            return lambda tick: True
        skipped, length = frozenset(self.unanswered_ticks), max(len(self.samples_s), 1)
        return lambda tick: tick % length not in skipped

    def describe(self) -> str:
        if self.distribution == ROS2_CONTROL:
            return ROS2_CONTROL
        if self.distribution == 'constant':
            return f'{self.low_s:g}'
        if self.distribution in BAG_SPECS.values():
            return f'{self.distribution.replace("_", "-")}:{self.source}'
        return f'{self.distribution}:{self.low_s:g}:{self.high_s:g}'

    def generator(self) -> Any:
        """A function () → one latency draw (s)."""
        if self.distribution == 'constant':
            value = self.low_s
            return lambda: value
        rng = np.random.default_rng(self.seed)
        if self.distribution == 'bag':
            trips = np.asarray(self.samples_s, dtype=float)
            return lambda: float(trips[rng.integers(trips.size)])
        if self.distribution == 'bag_sequence':
            sequence = itertools.cycle(self.samples_s)
            return lambda: next(sequence)
        if self.distribution == 'uniform':
            return lambda: float(rng.uniform(self.low_s, self.high_s))
        return lambda: max(0.0, float(rng.normal(self.low_s, self.high_s)))


def plant_time_quantum(plant: Any, period: float) -> float:
    """The plant's smallest step (s) if it integrates in whole steps (MuJoCo), else 0."""
    substeps = getattr(plant, 'substeps', None)
    return period / substeps(period) if callable(substeps) else 0.0


def check_latency(value: Any, period_s: float | None = None) -> float:
    """A constant latency (s) for the analysis from seconds or a SPEC: the mean of
    ``uniform``/``normal`` and of a bag's latencies; finite and >= 0.

    The mean (of a bag's latencies below ``OUTAGE_PERIODS`` periods; one run here had its
    last 111 commands 0.15–0.4 s late, which made its plain mean 9 ms), not the median or a
    high percentile: the plant's input over a period is
    affine in the arrival time d of its command ((d/L)·τ(k−1) + (1 − d/L)·τ(k), and so is the
    reported period mean), so a loop with independent random latencies has, to first order,
    the mean dynamics of the loop at the mean latency. Over thirteen live 1 kHz runs here
    (TDCIM, M̄ = 0.3 and 0.5, ``test/test_ros_latency_replay.py``) the mean put every run that
    chattered beyond its M̄'s critical latency and every one that tracked as in lockstep
    inside it; the median missed three M̄ = 0.3 runs that chattered mildly (1.26–1.52× the
    lockstep RMS), the p90 called M̄ = 0.3 runs unstable that tracked as in lockstep. (Those
    latencies came from the plant's efforts; its records, which bags have had since, give a
    mean up to 70 µs higher on a loaded host, where late commands are frequent.)
    """
    if value == ROS2_CONTROL:
        if period_s is None:
            raise ConfigError('latency: ros2_control is one sample period; the period is not '
                              'known here (give the latency in seconds)')
        return float(period_s)
    if isinstance(value, str) and not value.replace('.', '', 1).replace('e-', '', 1).isdigit():
        return LatencyModel.parse(value).mean_s
    latency = finite_float('latency', value)
    if latency < 0 or not math.isfinite(latency):
        raise ConfigError(f'latency: {value!r} must be >= 0 (s)')
    return latency


def latency_from_arguments(args: Any) -> LatencyModel | None:
    text = getattr(args, 'latency', None)
    return None if text is None else LatencyModel.parse(text, args.latency_seed)
