"""Transport latency between a controller and its plant, as a pure delay line.

The command computed from the sample at t = kL reaches the plant ``latency`` seconds later
and is applied from then on (zero-order hold); until it arrives the plant keeps the previous
command. This is what the live loop does (the real-time plant node applies each command from
its arrival, piecewise within the period, and reports the period's mean applied effort), so
an offline run with a latency shows what the live loop will do; :mod:`tdc_control.
loop_analysis` models the same thing exactly.

The latency is a constant, or drawn per command from ``uniform:LOW:HIGH``,
``normal:MEAN:STD`` (clipped at 0) or ``bag:DIR`` (the state → command round trips a bag
recorded, :func:`bag_round_trips`, resampled) with a seeded generator: the same seed, the
same run.
A command that arrives after a newer one has taken effect is dropped (it is stale).
Segment boundaries are rounded to the plant's integration quantum when it has one (MuJoCo
steps whole timesteps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.params import ConfigError, check_choice, finite_float

Array = np.ndarray
DISTRIBUTIONS = ('constant', 'uniform', 'normal', 'bag')


@dataclass(frozen=True)
class LatencyModel:
    """State → command latency in seconds: ``constant`` (``low_s``), ``uniform`` on
    [``low_s``, ``high_s``], or ``normal`` (mean ``low_s``, standard deviation ``high_s``),
    seeded."""

    distribution: str = 'constant'
    low_s: float = 0.0
    high_s: float = 0.0
    seed: int = 0
    samples_s: tuple[float, ...] = ()
    source: str = ''

    def __post_init__(self) -> None:
        check_choice('latency distribution', self.distribution, DISTRIBUTIONS)
        low, high = finite_float('latency', self.low_s), finite_float('latency', self.high_s)
        if low < 0 or (self.distribution == 'uniform' and high < low) or high < 0:
            raise ConfigError(f'latency: {self.describe()!r}: values must be >= 0 s (uniform: '
                              'LOW <= HIGH)')

    @classmethod
    def parse(cls, text: str, seed: int = 0) -> LatencyModel:
        """``S`` (seconds), ``uniform:LOW:HIGH`` or ``normal:MEAN:STD``."""
        if str(text).startswith('bag:'):
            directory = str(text)[4:]
            trips = bag_round_trips(directory)
            return cls('bag', float(np.median(trips)), float(trips.max()), seed,
                       tuple(float(v) for v in trips), directory)
        parts = str(text).split(':')
        try:
            if len(parts) == 1:
                return cls('constant', float(parts[0]), 0.0, seed)
            if len(parts) == 3 and parts[0] in ('uniform', 'normal'):
                return cls(parts[0], float(parts[1]), float(parts[2]), seed)
        except ValueError:
            pass
        raise ConfigError(f'latency: {text!r}: expected seconds (e.g. 0.0003), '
                          'uniform:LOW:HIGH, normal:MEAN:STD or bag:DIR')

    @property
    def mean_s(self) -> float:
        if self.distribution == 'uniform':
            return 0.5 * (self.low_s + self.high_s)
        if self.distribution == 'bag':
            return float(np.mean(self.samples_s))
        return self.low_s

    def describe(self) -> str:
        if self.distribution == 'constant':
            return f'{self.low_s:g}'
        if self.distribution == 'bag':
            return f'bag:{self.source}'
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
        if self.distribution == 'uniform':
            return lambda: float(rng.uniform(self.low_s, self.high_s))
        return lambda: max(0.0, float(rng.normal(self.low_s, self.high_s)))


def plant_time_quantum(plant: Any, period: float) -> float:
    """The plant's smallest step (s) if it integrates in whole steps (MuJoCo), else 0."""
    substeps = getattr(plant, 'substeps', None)
    return period / substeps(period) if callable(substeps) else 0.0


class DelayLine:
    """Commands in, plant stepped through the period's segments, reported effort out."""

    def __init__(self, model: LatencyModel, period: float, plant: Any) -> None:
        self.model = model
        self.period = float(period)
        self.plant = plant
        self.quantum = plant_time_quantum(plant, self.period)
        self._draw = model.generator()
        self._in_effect = np.asarray(plant.measure().effort, dtype=float).copy()
        self._in_effect_index = -1
        self._index = 0
        # (arrival time from the start of the present period (s), command index, effort)
        self._pending: list[tuple[float, int, Array]] = []

    def _round(self, offset: float) -> float:
        if self.quantum <= 0:
            return offset
        return round(offset / self.quantum) * self.quantum

    def step(self, effort: Any) -> Array:
        """Send τ(k) (computed now, at the sample) and advance the plant one period.

        Returns the period's mean effort as the plant reported it for each segment (what the
        real-time plant node reports in joint_states.effort).
        """
        command = np.asarray(effort, dtype=float).copy()
        self._pending.append((self._round(self._draw()), self._index, command))
        self._index += 1
        self._pending.sort(key=lambda item: (item[0], item[1]))
        elapsed = 0.0
        mean = np.zeros_like(self._in_effect)
        keep: list[tuple[float, int, Array]] = []
        for arrival, index, value in self._pending:
            if arrival >= self.period - 1e-12 * self.period:
                keep.append((arrival - self.period, index, value))
                continue
            if index < self._in_effect_index:
                continue                                    # stale: a newer one is in effect
            if arrival > elapsed:
                mean += self._advance(arrival - elapsed)
                elapsed = arrival
            self._in_effect, self._in_effect_index = value, index
        if self.period > elapsed:
            mean += self._advance(self.period - elapsed)
        self._pending = keep
        return mean / self.period

    def _advance(self, duration: float) -> Array:
        """Step the plant under the command in effect; the reported effort × duration."""
        if self.quantum > 0:
            duration = max(self.quantum, round(duration / self.quantum) * self.quantum)
        self.plant.step(self._in_effect, duration)
        return np.asarray(self.plant.measure().effort, dtype=float) * duration

    @property
    def in_effect(self) -> Array:
        return self._in_effect


def check_latency(value: Any) -> float:
    """A constant latency (s) for the analysis from seconds or a SPEC: the mean of
    ``uniform``/``normal``, the median round trip of ``bag:DIR``; finite and >= 0."""
    if isinstance(value, str) and not value.replace('.', '', 1).replace('e-', '', 1).isdigit():
        model = LatencyModel.parse(value)
        return model.low_s if model.distribution == 'bag' else model.mean_s
    latency = finite_float('latency', value)
    if latency < 0 or not math.isfinite(latency):
        raise ConfigError(f'latency: {value!r} must be >= 0 (s)')
    return latency


def add_latency_arguments(parser: Any) -> None:
    """``--latency SPEC`` and ``--latency-seed N`` (``tdc sim``)."""
    parser.add_argument('--latency', metavar='SPEC',
                        help='transport latency of each command: seconds (e.g. 0.0003), '
                        'uniform:LOW:HIGH or normal:MEAN:STD; the plant then reports the '
                        "period's mean applied effort, as the real-time plant node does")
    parser.add_argument('--latency-seed', type=int, default=0, metavar='N',
                        help='seed of the latency distribution (default 0)')


def latency_from_arguments(args: Any) -> LatencyModel | None:
    text = getattr(args, 'latency', None)
    return None if text is None else LatencyModel.parse(text, args.latency_seed)


def bag_round_trips(directory: str) -> Array:
    """State → command round trips (s) of a recorded live run: for each ``/effort_commands``
    message, its log time minus that of the ``/joint_states`` message with the same header
    stamp (the controller stamps a command with the state it answers). Both log times are
    the recorder's receipt, so its own delivery delay cancels to first order."""
    from tdc_control.bag.cdr import deserialize
    from tdc_control.bag.reader import BagReader
    reader = BagReader(directory)
    states: dict[int, int] = {}
    trips: list[float] = []
    for message in reader.messages(['/joint_states', '/effort_commands']):
        header = deserialize(message.data, message.type).header
        stamp = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
        if message.topic == '/joint_states':
            states.setdefault(stamp, message.log_time_ns)
        elif stamp in states:
            trips.append((message.log_time_ns - states.pop(stamp)) * 1e-9)
    values = np.asarray([t for t in trips if t >= 0], dtype=float)
    if not values.size:
        raise ConfigError(f'latency: bag:{directory}: no /effort_commands answering a '
                          '/joint_states stamp (needs both topics, commands stamped with the '
                          'state they answer)')
    return values
