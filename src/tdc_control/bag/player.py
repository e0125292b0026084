"""Play a bag back: the stored CDR bytes, at the recorded ``log_time`` intervals (÷ rate).

Publishers offer QoS adapted from the recorded offers (:func:`~tdc_control.bag.qos.
offer_from_recorded`, as rosbag2 does). With ``clock_hz`` a ``/clock`` (rosgraph_msgs/Clock)
carrying the bag time is published at that rate, for nodes on ``use_sim_time``.

Timing: each message is due at ``start + (log_time − first − start_offset) / rate`` on the
monotonic clock; the player sleeps until then (no busy wait) and never publishes early.
Pausing (``start_paused``, SIGUSR1 toggles) shifts the schedule by the time paused.

Before the first message the player waits, by default, until discovery has matched the
subscribers already running (the publishers' matched-subscription counts unchanged for
``SETTLE_QUIET_S``, at most ``SETTLE_MAX_S``): a volatile publisher's first messages are
otherwise lost to them. ``delay_s`` 0 publishes at once, S > 0 waits S seconds instead.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from tdc_control.bag import schema
from tdc_control.bag.metadata import BagError
from tdc_control.bag.qos import offer_from_recorded
from tdc_control.bag.reader import BagReader

CLOCK_TYPE = 'rosgraph_msgs/msg/Clock'


def parse_remaps(remaps: Sequence[str]) -> dict[str, str]:
    out = {}
    for text in remaps:
        source, sep, target = text.partition(':=')
        if not sep or not source.startswith('/') or not target.startswith('/'):
            raise BagError(f'--remap: {text!r} is not /from:=/to')
        out[source] = target
    return out


@dataclass
class PlayOptions:
    rate: float = 1.0
    loop: bool = False
    start_offset_s: float = 0.0
    topics: Sequence[str] = ()
    remaps: dict[str, str] = field(default_factory=dict)
    clock_hz: float = 0.0
    start_paused: bool = False
    # None: wait until the publishers' matched subscriptions settle (at most SETTLE_MAX_S);
    # 0: publish at once; S > 0: wait S seconds.
    delay_s: float | None = None
    # Start only when every topic's publisher has matched this many subscriptions (a
    # volatile subscriber misses what is published before the match); 0: do not wait.
    wait_for_subscribers: int = 0
    wait_timeout_s: float = 30.0

    def __post_init__(self) -> None:
        if not self.rate > 0.0:
            raise BagError(f'--rate: {self.rate!r} must be > 0')
        if self.start_offset_s < 0.0:
            raise BagError(f'--start-offset: {self.start_offset_s!r} must be >= 0')
        if self.clock_hz < 0.0:
            raise BagError(f'--clock: {self.clock_hz!r} must be >= 0 (Hz)')
        if self.delay_s is not None and not self.delay_s >= 0.0:
            raise BagError(f'--delay: {self.delay_s!r} must be >= 0')
        if self.wait_for_subscribers < 0:
            raise BagError(f'--wait-for-subscribers: {self.wait_for_subscribers!r} must be '
                           '>= 0')


ACK_TIMEOUT_S = 5.0
# The default wait before the first message: until no publisher's matched-subscription count
# has changed for SETTLE_QUIET_S after the first match, at most SETTLE_MAX_S in all (what
# nobody listens to costs that long). Fast DDS announces a new participant five times in its
# first 0.5 s, then every 3 s: on a loaded 2-core host, running subscribers matched the
# player's publishers after 0.7-2.8 s (a missed first round waits for the next), hence 4 s.
SETTLE_QUIET_S = 0.25
SETTLE_MAX_S = 4.0


def play(directory: str, options: PlayOptions, announce: Any = print) -> int:
    """Publish the bag; returns the number of messages published. Ends on SIGINT/SIGTERM."""
    from rclpy.duration import Duration

    from tdc_control.ros.session import tool_node

    reader = BagReader(directory)
    reader.verify()      # a damaged bag fails here, before anything is published
    unknown = [t for t in options.topics if t not in reader.topics]
    if unknown:
        raise BagError(f'--topics: {", ".join(unknown)} not in {directory} (it has '
                       f'{", ".join(reader.topics)})')
    selected = [t for t in reader.topics if not options.topics or t in options.topics]
    for topic in selected:                                  # fail early on unknown types
        try:
            schema.message_class(reader.topics[topic].type)
        except BagError as exc:
            raise BagError(f'{directory}: topic {topic}: {exc} (play the others with '
                           '--topics, or source the workspace that defines it)') from None
    state = {'stop': False, 'paused': options.start_paused}

    def on_stop(signum: int, frame: Any) -> None:
        state['stop'] = True

    def on_pause(signum: int, frame: Any) -> None:
        state['paused'] = not state['paused']

    handlers = {signal.SIGINT: on_stop, signal.SIGTERM: on_stop, signal.SIGUSR1: on_pause}
    published = 0
    with tool_node('tdc_bag_player', handlers) as node:
        publishers = {
            topic: node.create_publisher(
                schema.message_class(reader.topics[topic].type),
                options.remaps.get(topic, topic),
                offer_from_recorded(reader.topics[topic].offered_qos_profiles))
            for topic in selected}
        clock_pub = node.create_publisher(
            schema.message_class(CLOCK_TYPE), '/clock', 10) if options.clock_hz else None
        first_ns = reader.metadata.starting_time_ns
        offset_ns = int(options.start_offset_s * 1e9)
        rate = options.rate
        clock_period = 1.0 / options.clock_hz if options.clock_hz else 0.0
        if options.delay_s is None:
            _wait_until_matches_settle(publishers, state)
        elif options.delay_s:
            _sleep_until(time.monotonic() + options.delay_s, state)
        if options.wait_for_subscribers:
            _wait_for_subscribers(publishers, options.wait_for_subscribers,
                                  options.wait_timeout_s, state)
        if announce is not None:
            announce(f'playing {directory}: {len(selected)} topics at rate {rate:g}'
                     + (' (paused: send SIGUSR1 to start)' if state['paused'] else ''))
        clock = _Clock(clock_pub, clock_period, first_ns + offset_ns, rate)
        while not state['stop']:
            schedule = _Schedule(state, clock)
            for path in reader.paths:
                # Each file is read (decompressed, CRC-checked) before its first message is
                # due, so that reading never delays a publication.
                messages = list(reader.file_messages(path, selected))
                schedule.begin()
                for message in messages:
                    bag_ns = message.log_time_ns - first_ns
                    if bag_ns < offset_ns:
                        continue
                    if not schedule.wait_until((bag_ns - offset_ns) * 1e-9 / rate):
                        break
                    publishers[message.topic].publish(message.data)
                    published += 1
                if state['stop']:
                    break
            if not options.loop:
                break
        # A reliable subscriber must get the last messages too: destroying the writer
        # right after the last publish can drop what is still unacknowledged.
        for publisher in publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
    return published


def _wait_until_matches_settle(publishers: dict[str, Any], state: dict[str, bool],
                               quiet_s: float = SETTLE_QUIET_S,
                               limit_s: float = SETTLE_MAX_S) -> None:
    """Return once every publisher's matched subscriptions stopped changing: discovery
    matches the subscribers already running some time after a publisher appears, and what a
    volatile publisher sends before the match is lost to them. Nothing matched: the limit."""
    start = time.monotonic()
    counts = [p.get_subscription_count() for p in publishers.values()]
    changed = start if any(counts) else None
    while not state['stop']:
        now = time.monotonic()
        if now - start >= limit_s or (changed is not None and now - changed >= quiet_s):
            return
        time.sleep(0.01)
        latest = [p.get_subscription_count() for p in publishers.values()]
        if latest != counts:
            counts, changed = latest, time.monotonic()


def _wait_for_subscribers(publishers: dict[str, Any], count: int, timeout_s: float,
                          state: dict[str, bool]) -> None:
    deadline = time.monotonic() + timeout_s
    while not state['stop']:
        missing = [t for t, p in publishers.items() if p.get_subscription_count() < count]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise BagError(f'--wait-for-subscribers: {", ".join(missing)} did not match '
                           f'{count} subscription(s) within {timeout_s:g} s')
        time.sleep(0.01)


class _Clock:
    """Publishes /clock = the bag time the schedule has reached, every ``period`` s."""

    def __init__(self, publisher: Any, period: float, origin_ns: int, rate: float) -> None:
        self.publisher, self.period, self.origin_ns, self.rate = publisher, period, origin_ns, rate
        self.message = schema.message_class(CLOCK_TYPE)()
        self.next = 0.0

    def publish(self, elapsed_s: float) -> None:
        bag_ns = self.origin_ns + int(elapsed_s * self.rate * 1e9)
        self.message.clock.sec, self.message.clock.nanosec = divmod(max(bag_ns, 0),
                                                                    1_000_000_000)
        self.publisher.publish(self.message)
        self.next += self.period


class _Schedule:
    """Wall-clock schedule of one pass: ``wait_until(t)`` sleeps until ``t`` seconds after
    the start (plus the time spent paused), publishing /clock on the way."""

    def __init__(self, state: dict[str, bool], clock: _Clock) -> None:
        self.state, self.clock = state, clock
        self.start: float | None = None
        self.paused_s = 0.0

    def begin(self) -> None:
        if self.start is None:
            self.start = time.monotonic()
            self.clock.next = 0.0

    def wait_until(self, offset_s: float) -> bool:
        """False when playback was stopped."""
        assert self.start is not None
        state, clock = self.state, self.clock
        while not state['stop']:
            if state['paused']:
                t0 = time.monotonic()
                while state['paused'] and not state['stop']:
                    time.sleep(0.01)
                self.paused_s += time.monotonic() - t0
            elapsed = time.monotonic() - self.start - self.paused_s
            if clock.publisher is not None and clock.next <= min(offset_s, elapsed):
                clock.publish(elapsed)
                continue
            if elapsed >= offset_s:
                return True
            wake = offset_s if clock.publisher is None else min(offset_s, clock.next)
            time.sleep(max(0.0, wake - elapsed))
        return False


def _sleep_until(deadline: float, state: dict[str, bool]) -> None:
    while not state['stop'] and time.monotonic() < deadline:
        time.sleep(min(0.05, max(0.0, deadline - time.monotonic())))
