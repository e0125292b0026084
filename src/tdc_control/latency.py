"""Transport latency between a controller and its plant, as a pure delay line.

The command computed from the sample at t = kL reaches the plant ``latency`` seconds later
and is applied from then on (zero-order hold); until it arrives the plant keeps the previous
command. This is what the live loop does (the real-time plant node applies each command from
its arrival, piecewise within the period, and reports the period's mean applied effort), so
an offline run with a latency shows what the live loop will do; :mod:`tdc_control.
loop_analysis` models the same thing exactly.

The latency is a constant, or drawn per command from ``uniform:LOW:HIGH``,
``normal:MEAN:STD`` (clipped at 0) or ``bag:DIR`` (the sample → application latencies of a
recorded live run, :func:`bag_delays`, resampled) with a seeded generator: the same seed, the
same run; or ``bag-sequence:DIR``, those latencies tick by tick in their recorded order (a
live loop's late commands come in bursts, which resampling breaks up); or ``ros2_control``,
exactly one period L (a stock ros2_control chain writes the command of update k at k+1).
A command that arrives after a newer one has taken effect is dropped (it is stale).
Segment boundaries are rounded to the plant's integration quantum when it has one (MuJoCo
steps whole timesteps).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control import interface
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
# stamps below this (s) are a simulated time from 0, not a wall-clock time
SIM_TIME_START_S = 1.0
# where the plant records when each command took effect (tdc_plant_sim.plant_node)
APPLIED_TOPIC = interface.APPLIED_COMMANDS_TOPIC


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
                directory = str(text)[len(prefix):]
                _, trips, period = bag_delays(directory)
                samples = trips if distribution == 'bag' else bag_delay_sequence(directory)
                return cls(distribution, float(np.median(trips)), float(trips.max()), seed,
                           tuple(float(v) for v in samples), directory,
                           OUTAGE_PERIODS * period if period > 0 else math.inf, period)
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


class DelayLine:
    """Commands in, plant stepped through the period's segments, reported effort out."""

    def __init__(self, model: LatencyModel, period: float, plant: Any) -> None:
        if (model.distribution == 'bag_sequence' and model.period_s > 0
                and abs(model.period_s - period) > 1e-6 * period):
            # one latency per tick: at another L they would fall on other instants
            raise ConfigError(f'latency: {model.describe()}: the run was recorded at L = '
                              f'{model.period_s * 1e3:g} ms, this one has L = '
                              f'{period * 1e3:g} ms (sample_period); bag-sequence replays it '
                              'tick by tick at its own L (bag: resamples its latencies at '
                              'any L)')
        self.model = model
        self.period = float(period)
        self.plant = plant
        self.quantum = plant_time_quantum(plant, self.period)
        self._draw = ((lambda: self.period) if model.distribution == ROS2_CONTROL
                      else model.generator())
        self._in_effect = np.asarray(plant.measure().effort, dtype=float).copy()
        self._in_effect_index = -1
        self._index = 0                 # commands sent so far: one per period stepped
        # (arrival time from the start of the present period (s), command index, effort)
        self._pending: list[tuple[float, int, Array]] = []
        # the commands that took effect in the last period stepped: (command index, the
        # time it took effect (s, from the start of the run)), as the plant node reports
        self.applied: list[tuple[int, float]] = []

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
        start = (self._index - 1) * self.period          # this period's (s, from the run's)
        self.applied = []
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
            self.applied.append((index, start + elapsed))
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


def add_latency_arguments(parser: Any) -> None:
    """``--latency SPEC`` and ``--latency-seed N`` (``tdc sim``)."""
    parser.add_argument('--latency', metavar='SPEC',
                        help='transport latency of each command: seconds (e.g. 0.0003), '
                        "uniform:LOW:HIGH, normal:MEAN:STD, bag:DIR (a recorded live run's "
                        'latencies, resampled) or bag-sequence:DIR (the same, tick by tick in '
                        'their recorded order), or ros2_control (one period: read → '
                        'update → write of a stock ros2_control chain); the plant then '
                        'reports the '
                        "period's mean applied effort, as the real-time plant node does")
    parser.add_argument('--latency-seed', type=int, default=0, metavar='N',
                        help='seed of the latency distribution (default 0)')


def latency_from_arguments(args: Any) -> LatencyModel | None:
    text = getattr(args, 'latency', None)
    return None if text is None else LatencyModel.parse(text, args.latency_seed)


def bag_round_trips(directory: str) -> Array:
    """State → command latencies (s) of a recorded live run, one per command in stamp
    order (:func:`bag_delays`)."""
    return bag_delays(directory)[1]


def bag_delay_sequence(directory: str) -> Array:
    """The latencies (s) of :func:`bag_delays` per tick, tick 0 at stamp 0 when the stamps
    are the plant's simulated time (``tdc_plant_sim``: the first recorded command may answer
    tick 1; earlier ticks take its latency), else at the first command's stamp. A tick whose
    command the bag does not hold gets ``NEVER_ARRIVED_S``."""
    stamps, delays, period = bag_delays(directory)
    if not period > 0:
        raise ConfigError(f'latency: bag-sequence:{directory}: /joint_states has fewer than '
                          'two distinct stamps: no period to lay the latencies out on')
    first = stamps[0] if stamps[0] * 1e-9 > SIM_TIME_START_S else 0
    ticks = np.rint((stamps - first) * 1e-9 / period).astype(int)
    sequence = np.full(int(ticks[-1]) + 1, NEVER_ARRIVED_S)
    sequence[:ticks[0]] = delays[0]
    sequence[ticks] = delays
    return sequence


def bag_delays(directory: str, records: bool = True) -> tuple[Array, Array, float]:
    """State → command latencies (s) of a recorded live run, as the plant applied them:
    (command stamps (ns), latencies (s), the period L (s)), in stamp order (``records``
    False: from the efforts and send times even where the plant's records are there).

    The delay that matters is from the sample (the plant's tick, sim time kL) to the moment
    the plant applies the command τ(k) answering it. ``tdc_plant_sim`` (real time, or
    lockstep with a latency) says so itself on ``/tdc_plant_sim/applied_commands``: where the
    bag has that topic, its records are the latencies, exactly, and a command it does not
    list never took effect. Only a bag without it (another plant, a real drive) goes by the
    efforts and send times as follows; that way is exact for a command that takes effect
    within its own period and estimated for a later one (in 1 kHz runs here on a loaded host,
    up to one tick in three off by more than 20 µs, a mean latency 30–70 µs short, which made
    the replay of a chattering run 0.70× its RMS where the plant's records gave 0.98–1.02×).

    Without that topic: the real-time plant node reports the
    period's mean applied effort in the next ``/joint_states``, ē(k+1) = (d/L)·τ(k−1) +
    (1 − d/L)·τ(k) when τ(k) arrives d into the period, so d = L·(τ(k) − ē(k+1)) / (τ(k) −
    τ(k−1)) exactly (float64 efforts, commands and states in the same joint order; the joint
    whose command changed most). The recorder's log times miss the part the plant spends
    between its tick and the publication of the state (stepping the model, publishing) and
    see the rest through the recorder's own wake-ups (measured at 1 kHz here: a median
    0.19 ms where the plant applied 0.47 ms; a recorder stalled by a write, 0.4 s). The
    publishers' send times (``publish_time``: ``/effort_commands`` minus the
    ``/joint_states`` of the same stamp) do not depend on the recorder but miss the plant's
    part and the last leg too (0.21 ms), so they are used only for the ticks the efforts
    cannot resolve — a command that missed its period (d ≥ L), or a period with several
    commands — shifted by the median difference between the two on the resolved ticks. A
    bag whose efforts do not fit the period mean (a drive's measured effort) gives the
    send-time round trips. A lockstep bag
    gives 0: there the command takes effect at the sample in simulated time.
    """
    from tdc_control.bag.cdr import deserialize
    from tdc_control.bag.metadata import BagError
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import JOINT_STATE_TYPE, require_topic
    from tdc_control.ros.stamps import stamp_to_ns
    reader = BagReader(directory)
    for topic in ('/joint_states', '/effort_commands'):
        try:
            require_topic(reader, topic, (JOINT_STATE_TYPE,))
        except BagError as exc:
            raise ConfigError(f'latency: bag:{directory}: {exc} (the latency pairs each state '
                              'with the command stamped with it: a controller with '
                              'command_type joint_state)') from None
    if records and APPLIED_TOPIC in reader.topics:
        return _recorded_delays(reader)
    states: dict[int, tuple[int, Array]] = {}
    commands: dict[int, tuple[int, Array]] = {}
    for message in reader.messages(['/joint_states', '/effort_commands']):
        msg = deserialize(message.data, message.type)
        stamp = stamp_to_ns(msg.header.stamp)
        table = states if message.topic == '/joint_states' else commands
        table.setdefault(stamp, (message.publish_time_ns, np.asarray(msg.effort, dtype=float)))
    send_trips = {s: (commands[s][0] - states[s][0]) * 1e-9 for s in sorted(commands)
                  if s in states and commands[s][0] >= states[s][0]}
    if not send_trips:
        raise ConfigError(f'latency: bag:{directory}: no /effort_commands answering a '
                          '/joint_states stamp (needs both topics, commands stamped with the '
                          'state they answer)')
    stamps = np.asarray(list(send_trips), dtype=np.int64)
    applied = applied_delays(states, commands)
    if applied is None:
        period = float(np.median(np.diff(sorted(states)))) * 1e-9 if len(states) > 1 else 0.0
        return stamps, np.asarray(list(send_trips.values()), dtype=float), period
    resolved, period = applied
    offsets = [resolved[s] - send_trips[s] for s in resolved if s in send_trips
               and resolved[s] < period]
    shift = float(np.median(offsets)) if offsets else 0.0
    delays = []
    for stamp, trip in send_trips.items():
        delay = resolved.get(stamp)
        if delay is None or delay >= period:
            delay = max(trip + shift, period if delay is not None else 0.0)
        delays.append(delay)
    return stamps, np.asarray(delays, dtype=float), period


def recorded_latency_summary(directory: str) -> dict[str, float] | None:
    """The sample → applied latency of a recorded run by the plant's records (None for a
    bag without them): commands applied, the mean that ``--latency bag:`` analyses
    (outages, ``OUTAGE_PERIODS`` periods or more, left out; their count), p50, p99 and max
    (s), the fraction that took effect after the next sample (≥ L)."""
    from tdc_control.bag.reader import BagReader
    reader = BagReader(directory)
    if APPLIED_TOPIC not in reader.topics or not reader.topics[APPLIED_TOPIC].message_count:
        return None
    _, delays, period = _recorded_delays(reader)
    model = LatencyModel('bag', float(np.median(delays)), float(delays.max()),
                         samples_s=tuple(delays.tolist()), source=directory,
                         outage_s=OUTAGE_PERIODS * period if period > 0 else math.inf)
    p50, p99 = np.percentile(delays, [50, 99])
    return {'commands': float(delays.size), 'mean_s': model.mean_s,
            'outages': float(np.count_nonzero(delays >= model.outage_s)),
            'p50_s': float(p50), 'p99_s': float(p99), 'max_s': float(delays.max()),
            'late_fraction': float(np.mean(delays >= period)) if period > 0 else math.nan}


def _recorded_delays(reader: Any) -> tuple[Array, Array, float]:
    """:func:`bag_delays` from the plant's own records (``APPLIED_TOPIC``): per command stamp
    (``time_ref``) the first time it took effect (``header.stamp``); L from the
    /joint_states stamps."""
    from tdc_control.bag.cdr import deserialize
    from tdc_control.bag.metadata import BagError
    from tdc_control.bag.series import require_topic
    from tdc_control.ros.stamps import stamp_to_ns
    try:
        require_topic(reader, APPLIED_TOPIC, (interface.APPLIED_COMMANDS_TYPE,))
    except BagError as exc:
        raise ConfigError(f'latency: bag:{reader.directory}: {exc}') from None
    applied: dict[int, int] = {}
    states: set[int] = set()
    for message in reader.messages([APPLIED_TOPIC, '/joint_states']):
        msg = deserialize(message.data, message.type)
        if message.topic == '/joint_states':
            states.add(stamp_to_ns(msg.header.stamp))
        elif msg.source == interface.APPLIED_COMMANDS_SOURCE:
            applied.setdefault(stamp_to_ns(msg.time_ref), stamp_to_ns(msg.header.stamp))
    if not applied:
        raise ConfigError(f'latency: bag:{reader.directory}: {APPLIED_TOPIC} holds no record '
                          f'with source {interface.APPLIED_COMMANDS_SOURCE!r}')
    period = float(np.median(np.diff(sorted(states)))) * 1e-9 if len(states) > 1 else 0.0
    stamps = np.asarray(sorted(applied), dtype=np.int64)
    delays = np.asarray([applied[s] - s for s in stamps.tolist()], dtype=float) * 1e-9
    if (delays < 0).any():
        stamp = int(stamps[np.argmax(delays < 0)])
        raise ConfigError(f'latency: bag:{reader.directory}: {APPLIED_TOPIC}: the command '
                          f'stamped {stamp * 1e-9:.9f} s took effect before its stamp, at '
                          f"{applied[stamp] * 1e-9:.9f} s (expected the plant's time, on "
                          'the clock of its joint_states stamps)')
    return stamps, delays, period


def applied_delays(states: dict[int, tuple[int, Array]], commands: dict[int, tuple[int, Array]]
                   ) -> tuple[dict[int, float], float] | None:
    """Per command stamp, the delay (s) the plant's reported period-mean efforts resolve
    (:func:`bag_round_trips`; a value L means "not within its period"), and L; None if
    fewer than half the ticks fit the period-mean report."""
    stamps = sorted(states)
    if len(stamps) < 3:
        return None
    period = float(np.median(np.diff(stamps))) * 1e-9
    tolerance = 1e-9 * period
    resolved: dict[int, float] = {}
    tried = 0
    for before, stamp, after in zip(stamps, stamps[1:], stamps[2:]):
        if stamp not in commands or before not in commands:
            continue
        new, old = commands[stamp][1], commands[before][1]
        mean = states[after][1]
        if new.shape != old.shape or mean.shape != new.shape or not new.size:
            continue
        change = new - old
        j = int(np.argmax(np.abs(change)))
        if abs(change[j]) <= 1e-9 * max(1.0, abs(new[j])):
            continue                            # no change: the mean cannot tell when
        tried += 1
        delay = (after - stamp) * 1e-9 * (new[j] - mean[j]) / change[j]
        if -tolerance <= delay <= period + tolerance:
            resolved[stamp] = min(max(delay, 0.0), period)
    if tried == 0 or len(resolved) < 0.5 * tried:
        return None
    return resolved, period
