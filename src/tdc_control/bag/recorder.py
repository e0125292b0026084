"""Record topics into a bag: rclpy raw subscriptions, discovery polling, QoS matched to offers.

The CDR bytes are stored exactly as received (``raw=True``: never deserialised and
re-serialised). Every ``poll_s`` the graph is searched for selected topics that have
publishers; each new one gets a subscription whose QoS accepts every offer
(:func:`~tdc_control.bag.qos.request_for_offers`). ``log_time`` is the reception time the
middleware stamps, ``publish_time`` the publisher's source time.

Loss check: DDS numbers each publisher's samples (``publication_sequence_number``); while a
topic has one publisher, a gap in its numbers is a lost message. The counts are reported on
close (``lost`` per topic; None where more than one publisher made the numbers ambiguous).

Names: as rosbag2's recorder does, each topic named on the command line is resolved by the
recorder node (``rcl_node_resolve_name``): a relative name gets the node's namespace
(``--ros-args -r __ns:=/robot``), ``~`` the node's name (``tdc_bag_recorder``), then the
remapping rules (``--ros-args -r joint_states:=/arm/joint_states``) apply.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rclpy.node import Node

from tdc_control.bag import schema
from tdc_control.bag.metadata import BagError
from tdc_control.bag.qos import profile_to_dict, request_for_offers
from tdc_control.bag.writer import BagWriter
from tdc_control.ros.input import RawTaker, single_type, take_all

BATCH_S = 0.002


@dataclass
class TopicStats:
    received: int = 0
    first_seq: int | None = None
    last_seq: int = 0
    gaps: int = 0
    ambiguous: bool = False
    publishers: int = 0

    def count(self, seq: int | None) -> None:
        self.received += 1
        if seq is None or seq <= 0:
            return
        if self.first_seq is None:
            self.first_seq = seq
        elif seq > self.last_seq + 1:
            self.gaps += seq - self.last_seq - 1
        elif seq <= self.last_seq:
            # A second publisher (or a restarted one): the numbering is not one series.
            self.ambiguous = True
        self.last_seq = max(self.last_seq, seq)

    @property
    def lost(self) -> int | None:
        return None if self.ambiguous or self.publishers > 1 else self.gaps


@dataclass
class Selection:
    """Which topics to record: explicit names, ``--all``, ``--regex``, minus ``--exclude``."""

    topics: Sequence[str] = ()
    all: bool = False
    regex: str | None = None
    exclude: str | None = None
    _regex: Any = field(init=False, default=None)
    _exclude: Any = field(init=False, default=None)

    def __post_init__(self) -> None:
        for name, value in (('regex', self.regex), ('exclude', self.exclude)):
            if value is not None:
                try:
                    setattr(self, f'_{name}', re.compile(value))
                except re.error as exc:
                    raise BagError(f'--{name}: {value!r} is not a regular expression '
                                   f'({exc})') from None
        if not (self.topics or self.all or self.regex):
            raise BagError('topics: name topics to record, or give --all or --regex')

    def resolve(self, resolver: Callable[[str], str]) -> None:
        """Expand and remap the named topics (``resolver``: the node's resolve_topic_name)."""
        resolved = []
        for name in self.topics:
            try:
                resolved.append(resolver(name))
            except Exception as exc:   # rclpy raises its RCLError types on invalid names
                raise BagError(f'topics: {name!r} is not a valid topic name '
                               f'({type(exc).__name__}: {exc})') from None
        self.topics = resolved

    def selects(self, topic: str) -> bool:
        if self._exclude is not None and self._exclude.fullmatch(topic):
            return False
        return (self.all or topic in self.topics
                or (self._regex is not None and self._regex.fullmatch(topic) is not None))


class Recorder:
    """Subscribe to the selected topics on ``node`` and write what arrives to ``writer``."""

    def __init__(self, node: Node, writer: BagWriter, selection: Selection,
                 poll_s: float = 0.1, announce: Any = None) -> None:
        self.node = node
        self.writer = writer
        self.selection = selection
        self.stats: dict[str, TopicStats] = {}
        self._subscriptions: dict[str, Any] = {}
        self._takers: list[RawTaker] = []
        self._announce = announce
        selection.resolve(node.resolve_topic_name)
        self._poll_timer = node.create_timer(poll_s, self.discover)
        self._flush_timer = node.create_timer(min(0.2, writer.flush_interval_s), self._flush)
        self.discover()

    def _flush(self) -> None:
        self.writer.flush_if_due()

    def discover(self) -> None:
        """Subscribe to every selected topic that has a publisher now."""
        for name, types in self.node.get_topic_names_and_types():
            if name in self._subscriptions:
                self.stats[name].publishers = max(self.stats[name].publishers,
                                                  self.node.count_publishers(name))
                continue
            if not self.selection.selects(name):
                continue
            type_name = single_type(self.node, name, types, 'recording')
            publishers = self.node.get_publishers_info_by_topic(name) if type_name else None
            if type_name is None or not publishers:
                continue
            self._subscribe(name, type_name, publishers)

    def _subscribe(self, name: str, type_name: str, publishers: list[Any]) -> None:
        try:
            cls = schema.message_class(type_name)
            schema.message_definition(type_name)
        except ValueError as exc:
            self.node.get_logger().warning(f'not recording {name}: {exc}')
            self._subscriptions[name] = None
            self.stats[name] = TopicStats()
            return
        offers = [profile_to_dict(p.qos_profile) for p in publishers]
        hashes = {str(p.topic_type_hash) for p in publishers}
        type_hash = hashes.pop() if len(hashes) == 1 else schema.type_hash(type_name)
        if not type_hash.startswith('RIHS01_'):
            type_hash = schema.type_hash(type_name)
        self.writer.add_topic(name, type_name, offers, type_hash)
        stats = self.stats[name] = TopicStats(publishers=len(publishers))
        writer = self.writer

        def store(data: bytes, info: dict[str, Any]) -> None:
            writer.write(name, data, info['received_timestamp'], info['source_timestamp'],
                         info.get('publication_sequence_number') or 0)
            stats.count(info.get('publication_sequence_number'))

        def callback(data: bytes, info: dict[str, Any]) -> None:
            store(data, info)
            take_all(self._takers)

        sub = self.node.create_subscription(
            cls, name, callback, request_for_offers(offers), raw=True)  # type: ignore[arg-type]
        self._subscriptions[name] = sub
        self._takers.append((sub, cls, store))
        if self._announce is not None:
            self._announce(f'recording {name} ({type_name})')


    def report(self) -> dict[str, dict[str, Any]]:
        return {name: {'received': s.received, 'lost': s.lost}
                for name, s in sorted(self.stats.items())}


def record(output: str, selection: Selection, compression: str = 'zstd', max_size: int = 0,
           max_duration_s: float = 0.0, flush_interval_s: float = 1.0,
           announce: Any = print, stop: Any = None, ros_args: Sequence[str] = ()
           ) -> tuple[Any, dict[str, dict[str, Any]]]:
    """Record until SIGINT/SIGTERM (or ``stop()`` returns True); finish the bag cleanly.
    ``ros_args``: what follows ``--ros-args`` (namespace, remapping rules).

    Returns (metadata, per-topic report).
    """
    from rclpy.executors import SingleThreadedExecutor

    from tdc_control.ros.session import StopFlag, tool_node

    writer = BagWriter(output, compression, max_size, max_duration_s, flush_interval_s)
    stopping = StopFlag()
    try:
        with tool_node('tdc_bag_recorder', stopping.handlers(), ros_args) as node:
            recorder = Recorder(node, writer, selection, announce=announce)
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            if announce is not None:
                announce(f'recording to {output}')
            while not stopping.is_set and (stop is None or not stop()):
                executor.spin_once(timeout_sec=0.05)
                # Let messages gather: one executor round trip (~0.1-0.2 ms of wait-set
                # rebuilding) then takes a batch instead of one message. The reception time
                # the middleware stamps (log_time) is not affected; the reader queues are
                # deep.
                time.sleep(BATCH_S)
            # Take what is already queued before closing.
            deadline = time.monotonic() + 0.2
            while time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            executor.remove_node(node)
            report = recorder.report()
    finally:
        metadata = writer.close()      # also when the node could not be created
    return metadata, report
