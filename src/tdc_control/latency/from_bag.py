"""The latencies of a recorded run, from the plant's records of when each command took effect
(``~/applied_commands``) or, where a bag has none, from its reported period-mean efforts.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tdc_control import interface
from tdc_control.latency.model import (
    NEVER_ARRIVED_S,
    OUTAGE_PERIODS,
    LatencyModel,
)
from tdc_control.params import ConfigError

Array = np.ndarray


# where the plant records when each command took effect (tdc_plant_sim.plant_node)
APPLIED_TOPIC = interface.APPLIED_COMMANDS_TOPIC


def bag_round_trips(directory: str) -> Array:
    """State → command latencies (s) of a recorded live run, one per command in stamp
    order (:func:`bag_delays`)."""
    return bag_delays(directory)[1]


def bag_delay_sequence(directory: str,
                       delays: tuple[Array, Array, float] | None = None
                       ) -> tuple[Array, tuple[int, ...]]:
    """The latencies (s) of :func:`bag_delays` per tick, and the ticks whose
    ``/joint_states`` sample no ``/effort_commands`` message answers (``delays``: what
    :func:`bag_delays` gave for the bag, if the caller has it).

    Tick 0 is the first answered sample: where the live controller started (its law and its
    reference start from the first sample it answers; a real-time plant node holds its brake
    until that command). A tick whose command never took effect gets ``NEVER_ARRIVED_S``; the
    ticks before the first that did take its latency (a recorder that joined late missed
    their records). The unanswered ticks, between the first and the last answered one, are
    the samples the controller never saw (its input keeps only the newest sample, so a loop
    that fell behind skips to it, and the live loop re-initialises its history on the next
    one)."""
    stamps, latencies, period = bag_delays(directory) if delays is None else delays
    first, unanswered = _answered_ticks(directory, period)
    ticks = np.rint((stamps - first) * 1e-9 / period).astype(int)
    sequence = np.full(int(ticks[-1]) + 1, NEVER_ARRIVED_S)
    sequence[:max(int(ticks[0]), 0)] = latencies[0]
    sequence[ticks] = latencies
    return sequence, unanswered


def _answered_ticks(directory: str, period: float) -> tuple[int, tuple[int, ...]]:
    """(the stamp (ns) of the first sample a command answers, the unanswered ticks from it
    up to the last answered one)."""
    from tdc_control.bag.cdr import deserialize
    from tdc_control.bag.reader import BagReader
    from tdc_control.ros.stamps import stamp_to_ns
    if not period > 0:
        raise ConfigError(f'latency: bag-sequence:{directory}: /joint_states has fewer than '
                          'two distinct stamps: no period to lay the latencies out on')
    seen: dict[str, set[int]] = {'/joint_states': set(), '/effort_commands': set()}
    for message in BagReader(directory).messages(list(seen)):
        stamp = deserialize(message.data, message.type).header.stamp
        seen[message.topic].add(stamp_to_ns(stamp))
    answered = seen['/effort_commands'] & seen['/joint_states']
    if not answered:
        raise ConfigError(f'latency: bag-sequence:{directory}: no /effort_commands answering '
                          'a /joint_states stamp')
    first, last = min(answered), max(answered)
    missed = sorted(s for s in seen['/joint_states'] - answered if first < s < last)
    return first, tuple(int(round((s - first) * 1e-9 / period)) for s in missed)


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
